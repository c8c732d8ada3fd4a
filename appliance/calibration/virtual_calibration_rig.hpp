// SPDX-License-Identifier: MIT
// CalibrationRig on the virtual rig: the ring (with its true responses) lighting a white card.
#pragma once

#include "calibration_rig.hpp"
#include "rfcam/rig/renderer.hpp"

#include <cstdint>

namespace rfcam::calib {

/// The calibration target: a flat, fronto-parallel, white Lambertian card
/// filling the view at `distance_mm`.
struct WhiteTarget {
    int width = 160;
    int height = 120;
    double distance_mm = 500.0;
    float albedo = 0.85f;
};

/// A white-card scene for the virtual rig.
sim::Scene make_white_target(const WhiteTarget& target);

class VirtualCalibrationRig final : public CalibrationRig {
public:
    /// Sets up the virtual rig on the white card. Returns empty on success.
    std::string setup(const sim::RingModel& ring, const WhiteTarget& target = {}, const sim::LightModel& light = {},
                      const sim::SensorModel& sensor = {});

    [[nodiscard]] Rig rig() const override { return rig_.ring().rig; }
    [[nodiscard]] double nominal_exposure_ms() const override { return rig_.exposure_ms(); }
    std::string capture(const std::vector<double>& duty, double exposure_ms, ColorImage& out) override;
    [[nodiscard]] std::string describe() const override { return description_; }
    /// The sensor model's tone curve and the gain auto exposure settled on.
    [[nodiscard]] CameraTone tone_curve() const override;
    [[nodiscard]] double analog_gain() const override { return rig_.analog_gain(); }

    [[nodiscard]] int frames() const { return frames_; }
    sim::VirtualRig& virtual_rig() { return rig_; }

private:
    sim::VirtualRig rig_;
    std::vector<float> duty_;
    std::string description_;
    int frames_ = 0;
};

} // namespace rfcam::calib
