// SPDX-License-Identifier: MIT
// rfcam-rig-bench: how fast the virtual rig renders (per frame, and scene setup), as one JSON object.
//
//   rfcam-rig-bench [--quick] [--scene NAME] [--size WxH] [--frames N]
//
// The per-frame figure is what the live virtual camera pays for each frame
// the MCU lights (M1/M2 alternating, with noise); setup is paid once per scene.
#include "rfcam/rig/capture.hpp"
#include "rfcam/rig/patterns.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
}

} // namespace

int main(int argc, char** argv) {
    using namespace rfcam::sim;
    bool quick = false;
    std::string scene = "bin";
    int w = 1024, h = 768, frames = 60, setups = 5;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--quick") quick = true;
        else if (a == "--scene" && i + 1 < argc) scene = argv[++i];
        else if (a == "--size" && i + 1 < argc) {
            if (std::sscanf(argv[++i], "%dx%d", &w, &h) != 2) return std::fprintf(stderr, "rfcam-rig-bench: --size WxH\n"), 2;
        } else if (a == "--frames" && i + 1 < argc) frames = std::max(1, std::atoi(argv[++i]));
        else return std::fprintf(stderr, "usage: rfcam-rig-bench [--quick] [--scene NAME] [--size WxH] [--frames N]\n"), 2;
    }
    if (quick) frames = std::min(frames, 15), setups = 2;

    SceneRequest req;
    req.name = scene;
    req.width = w, req.height = h, req.size_given = true;
    Scene s;
    auto t0 = Clock::now();
    if (auto e = make_scene(req, s); !e.empty()) return std::fprintf(stderr, "rfcam-rig-bench: %s\n", e.c_str()), 1;
    const double scene_ms = ms_since(t0);

    const RingModel ring = RingModel::regular(8);
    VirtualRig rig;
    std::vector<double> setup_ms;
    for (int k = 0; k < setups; ++k) {
        t0 = Clock::now();
        if (auto e = rig.setup(s, ring, LightModel{}, SensorModel{}); !e.empty())
            return std::fprintf(stderr, "rfcam-rig-bench: %s\n", e.c_str()), 1;
        setup_ms.push_back(ms_since(t0));
    }
    t0 = Clock::now();
    GroundTruth gt;
    compute_ground_truth(s, ring, gt);
    const double gt_ms = ms_since(t0);

    const std::vector<float> m1 = duty_m1(ring.rig), m2 = duty_m2(ring.rig), flash = duty_flash(ring.rig, 3);
    rfcam::ColorImage out;
    std::vector<double> frame_ms, flash_ms;
    FrameRequest r;
    for (int k = 0; k < frames + 2; ++k) {
        r.duty = k % 2 ? m2 : m1;
        r.noise_seed = static_cast<std::uint64_t>(k);
        t0 = Clock::now();
        rig.render(r, out);
        if (k >= 2) frame_ms.push_back(ms_since(t0)); // the first frames size the output
    }
    for (int k = 0; k < std::max(3, frames / 4); ++k) {
        r.duty = flash;
        t0 = Clock::now();
        rig.render(r, out);
        flash_ms.push_back(ms_since(t0));
    }
    const double med = median(frame_ms);
    const auto round_to = [](double v, int digits) {
        const double k = std::pow(10.0, digits);
        return std::round(v * k) / k;
    };
    const nlohmann::ordered_json report = {
        {"bench", "rfcam-rig"},
        {"scene", scene},
        {"width", w},
        {"height", h},
        {"leds", 8},
        {"frames", static_cast<int>(frame_ms.size())},
        {"frame_ms_median", round_to(med, 3)},
        {"frame_ms_min", round_to(*std::min_element(frame_ms.begin(), frame_ms.end()), 3)},
        {"fps_one_core", round_to(med > 0 ? 1000.0 / med : 0.0, 1)},
        {"single_led_frame_ms_median", round_to(median(flash_ms), 3)},
        {"setup_ms_median", round_to(median(setup_ms), 1)},
        {"scene_build_ms", round_to(scene_ms, 1)},
        {"ground_truth_ms", round_to(gt_ms, 1)},
        {"quick", quick},
    };
    std::printf("%s\n", report.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace).c_str());
    return 0;
}
