// SPDX-License-Identifier: MIT
// rfcam-test-scene: writes a hand-built test scene (an octagon in front of a
// textured plane, lit by an ideal ring) as PNG files, with its exact edges.
// Usage: rfcam-test-scene OUTDIR [WIDTH HEIGHT]
#include "image_io.hpp"
#include "rig_file.hpp"
#include "synthetic.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

using namespace rfcam;

int main(int argc, char** argv) {
    if (argc != 2 && argc != 4) {
        std::fprintf(stderr, "usage: rfcam-test-scene OUTDIR [WIDTH HEIGHT]\n");
        return 2;
    }
    const std::string dir = argv[1];
    const int w = argc == 4 ? std::atoi(argv[2]) : 320, h = argc == 4 ? std::atoi(argv[3]) : 240;
    if (w < 32 || h < 32 || w > 4096 || h > 4096) {
        std::fprintf(stderr, "rfcam-test-scene: size must be 32..4096\n");
        return 2;
    }
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    const Rig rig = Rig::regular(8);
    test::SceneSpec s;
    s.width = w;
    s.height = h;
    s.shadow_px = std::max(4.0, h / 40.0);
    s.ambient = 0.05;
    s.occluder = test::Polygon::regular({w / 2.0 + 0.3, h / 2.0 + 0.3}, h / 4.0, 8, 0.0);
    s.texture.resize(static_cast<std::size_t>(3 * w * h));
    const double palette[4][3] = {{1.0, 0.6, 0.6}, {0.6, 1.0, 0.6}, {0.6, 0.6, 1.0}, {1.0, 1.0, 0.6}};
    const int cell = std::max(8, h / 12);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int k = 0; k < 3; ++k)
                s.texture[static_cast<std::size_t>(3 * (y * w + x) + k)] = palette[(x / cell + 2 * (y / cell)) % 4][k];
    for (auto [name, img] : {std::pair{"m1.png", test::render(s, rig, 0.0)},
                             std::pair{"m2.png", test::render(s, rig, 180.0)}}) {
        if (auto err = save_color_png(dir + "/" + name, img); !err.empty()) {
            std::fprintf(stderr, "rfcam-test-scene: %s\n", err.c_str());
            return 1;
        }
    }
    const auto want = test::expected_edges(s, rig);
    Plane<std::uint8_t> gt(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) gt.at(x, y) = want.label[static_cast<std::size_t>(y * w + x)];
    save_gray_png(dir + "/gt_labels.png", gt.view());
    RigFile rf;
    rf.name = "rainbow-8";
    rf.rig = rig;
    std::ofstream(dir + "/rig.toml") << rig_to_toml(rf, false);
    return 0;
}
