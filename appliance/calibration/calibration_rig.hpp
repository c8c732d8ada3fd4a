// SPDX-License-Identifier: MIT
// What the calibration routine drives: flash given duty cycles, return the frame.
//
// rfcamd implements this over its own camera and MCU link, holding the
// stream (StreamCalibrationRig); VirtualCalibrationRig renders the virtual
// rig's ring in front of a white card directly, for tests of the routine.
// The routine calls it from its own thread, one frame at a time.
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/pipeline/rig.hpp"

#include <string>
#include <vector>

namespace rfcam::calib {

class CalibrationRig {
public:
    virtual ~CalibrationRig() = default;

    /// The ring: LED angles and M1 hues, in ring order (the table's LED order).
    [[nodiscard]] virtual Rig rig() const = 0;
    /// The exposure a normal frame uses; the routine exposes relative to it.
    [[nodiscard]] virtual double nominal_exposure_ms() const = 0;
    /// Lights `duty` (N*3 values in [0, 1], (R, G, B) per LED in LED order)
    /// for one frame of `exposure_ms` (the flash spanning the exposure) and
    /// returns it. Returns empty on success, else what failed.
    virtual std::string capture(const std::vector<double>& duty, double exposure_ms, ColorImage& out) = 0;
    /// One line for the calibration file's metadata ("virtual rig ...", a serial number).
    [[nodiscard]] virtual std::string describe() const = 0;
};

} // namespace rfcam::calib
