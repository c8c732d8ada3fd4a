// SPDX-License-Identifier: MIT
// A scene with known answers for the rig tests: a fronto-parallel card in front of a wall.
#pragma once

#include "rfcam/rig/renderer.hpp"
#include "rfcam/rig/scene.hpp"

namespace rfcam::sim::test {

/// A rectangular card (pixels [x0, x1] x [y0, y1]) at depth z_card_mm in
/// front of a wall at z_wall_mm, both facing the camera, gray albedo. The
/// card's sides are invisible (it spans the optical axis), so only its front
/// face and the wall are seen and every contour is a sharp step.
inline Scene card_scene(int w, int h, int x0, int x1, int y0, int y1, float z_card_mm, float z_wall_mm,
                        float albedo = 0.6f) {
    Scene s;
    s.name = "card";
    s.camera = Camera::for_size(w, h);
    s.depth_mm.resize(w, h, z_wall_mm);
    for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) s.depth_mm.at(x, y) = z_card_mm;
    for (auto& a : s.albedo) a.resize(w, h, albedo);
    s.normal[0].resize(w, h, 0.0f);
    s.normal[1].resize(w, h, 0.0f);
    s.normal[2].resize(w, h, -1.0f);
    return s;
}

/// A noise-free, blur-free, linear sensor without ambient light, black
/// level or fixed pattern: images are the physics alone (quantized to 8 bits).
inline void clean(LightModel& light, SensorModel& sensor) {
    light.ambient_per_ms = {0.0, 0.0, 0.0};
    sensor.noise = false;
    sensor.tone = ToneCurve::Linear;
    sensor.prnu = 0.0;
    sensor.adc_bits = 0;
    sensor.blur_sigma_px = 0.0;
    sensor.black_level_dn = 0.0;
    sensor.auto_exposure = true;
}

} // namespace rfcam::sim::test
