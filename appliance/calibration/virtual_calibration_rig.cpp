// SPDX-License-Identifier: MIT
// CalibrationRig on the virtual rig: the ring (with its true responses) lighting a white card.
#include "virtual_calibration_rig.hpp"

namespace rfcam::calib {

sim::Scene make_white_target(const WhiteTarget& t) {
    sim::Scene s;
    s.name = "white-card";
    s.camera = sim::Camera::for_size(t.width, t.height);
    s.depth_mm.resize(t.width, t.height, static_cast<float>(t.distance_mm));
    for (auto& a : s.albedo) a.resize(t.width, t.height, t.albedo);
    s.normal[0].resize(t.width, t.height, 0.0f);
    s.normal[1].resize(t.width, t.height, 0.0f);
    s.normal[2].resize(t.width, t.height, -1.0f);
    return s;
}

std::string VirtualCalibrationRig::setup(const sim::RingModel& ring, const WhiteTarget& target,
                                         const sim::LightModel& light, const sim::SensorModel& sensor) {
    frames_ = 0;
    description_ = "virtual rig, " + std::to_string(ring.rig.size()) + " LEDs, white card at " +
                   std::to_string(static_cast<int>(target.distance_mm)) + " mm, " + std::to_string(target.width) + "x" +
                   std::to_string(target.height) + (ring.response.empty() ? ", ideal LEDs" : ", non-ideal LEDs");
    return rig_.setup(make_white_target(target), ring, light, sensor);
}

CameraTone VirtualCalibrationRig::tone_curve() const {
    const sim::SensorModel& s = rig_.sensor();
    CameraTone t;
    t.curve = s.tone;
    t.gamma = s.gamma;
    t.black_level_dn = s.black_level_dn;
    return t;
}

std::string VirtualCalibrationRig::capture(const std::vector<double>& duty, double exposure_ms, ColorImage& out) {
    if (!rig_.ready()) return "virtual rig not set up";
    if (duty.size() != static_cast<std::size_t>(3 * rig_.leds()))
        return "expected " + std::to_string(3 * rig_.leds()) + " duties, got " + std::to_string(duty.size());
    duty_.resize(duty.size());
    for (std::size_t i = 0; i < duty.size(); ++i) duty_[i] = static_cast<float>(duty[i]);
    sim::FrameRequest req;
    req.duty = duty_;
    req.exposure_ms = exposure_ms;
    // A fresh noise draw per frame, as a real sensor gives.
    req.noise_seed = 0xCA11B000ull + static_cast<std::uint64_t>(frames_++);
    return rig_.render(req, out);
}

} // namespace rfcam::calib
