// SPDX-License-Identifier: MIT
// The replay camera backend: frames and LED-controller tags from a manifest, and its errors.
#include "../appliance/run_tool.hpp" // TempDir, write_text
#include "image_io.hpp"
#include "rfcam/camera/replay_camera.hpp"

#include <cstdlib>
#include <doctest/doctest.h>
#include <filesystem>
#include <fstream>

using namespace rfcam;
using namespace rfcam::camera;

namespace {

using test::TempDir;
using test::write_text;

/// Writes n 32x24 frames whose first pixel's red channel is the frame index.
void write_frames(const TempDir& d, int n) {
    for (int i = 0; i < n; ++i) {
        ColorImage img(32, 24);
        for (auto& v : img.pixels) v = 40;
        img.at(0, 0)[0] = static_cast<std::uint8_t>(i);
        std::string name = "f";
        name += std::to_string(i);
        name += ".png";
        REQUIRE(save_color_png((d.path / name).string(), img).empty());
    }
}

} // namespace

TEST_CASE("replay: frames in manifest order with their slots, sequences and increasing timestamps") {
    TempDir d;
    write_frames(d, 4);
    write_text(d / "manifest.toml", "fps = 100.0\nloop = false\n"
                             "[[frame]]\nfile = \"f0.png\"\nslot = 0\n[[frame]]\nfile = \"f1.png\"\nslot = 1\n"
                             "[[frame]]\nfile = \"f2.png\"\nslot = 0\ncounter = 7\n[[frame]]\nfile = \"f3.png\"\nslot = 1\n");
    std::string err;
    auto cam = ReplayCamera::open(d.path.string(), err);
    REQUIRE_MESSAGE(cam, err);
    CHECK(cam->width() == 32);
    CHECK(cam->height() == 24);
    REQUIRE(cam->start() == 0);
    std::uint64_t last_ts = 0;
    for (int i = 0; i < 4; ++i) {
        CAPTURE(i);
        CameraFrame f;
        REQUIRE(cam->next_frame(f, 2000) == 1); // 1: a frame, 0: timeout
        std::uint8_t r, g, b;
        f.image.rgb(0, 0, r, g, b);
        CHECK(r == i);
        CHECK(f.sequence == static_cast<std::uint64_t>(i));
        CHECK(f.sensor_timestamp_ns > last_ts);
        last_ts = f.sensor_timestamp_ns;
        ReplayTag t;
        REQUIRE(cam->next_tag(t, 2000));
        CHECK(t.slot == i % 2);
        CHECK(t.frame_counter == (i == 2 ? 7u : static_cast<std::uint32_t>(i)));
        CHECK(t.exposure_start_ns == f.sensor_timestamp_ns);
        cam->release(f);
    }
    cam->stop();
}

TEST_CASE("replay: a bad manifest or frame is refused naming the file and key") {
    TempDir d;
    write_frames(d, 2);
    std::string err;
    CHECK_FALSE(ReplayCamera::open((d.path / "nowhere").string(), err));
    CHECK(err.find("manifest.toml") != std::string::npos);
    write_text(d / "manifest.toml", "fps = 10\n[[frame]]\nfile = \"missing.png\"\nslot = 0\n");
    CHECK_FALSE(ReplayCamera::open(d.path.string(), err));
    CHECK(err.find("missing.png") != std::string::npos);
    write_text(d / "manifest.toml", "fps = 10\n[[frame]]\nfile = \"f0.png\"\nslot = 5\n");
    CHECK_FALSE(ReplayCamera::open(d.path.string(), err));
    CHECK(err.find("slot") != std::string::npos);
    write_text(d / "manifest.toml", "fps = 10\nbogus = 1\n[[frame]]\nfile = \"f0.png\"\nslot = 0\n");
    CHECK_FALSE(ReplayCamera::open(d.path.string(), err));
    CHECK(err.find("bogus") != std::string::npos);
}

TEST_CASE("replay: nan, inf and non-integer numbers in the manifest are refused naming the key") {
    TempDir d;
    write_frames(d, 1);
    const std::string frame = "[[frame]]\nfile = \"f0.png\"\nslot = 0\n";
    struct Case {
        std::string manifest, expect;
    } cases[] = {
        // fps = nan passed (nan <= 0 and nan > 1000 are both false): 1e9 / nan in loop() was undefined behaviour.
        {"fps = nan\n" + frame, "manifest.toml: fps: must be a number in (0, 1000]"},
        {"fps = -nan\n" + frame, "manifest.toml: fps: must be a number in (0, 1000]"},
        {"fps = inf\n" + frame, "manifest.toml: fps: must be a number in (0, 1000]"},
        {"fps = \"10\"\n" + frame, "manifest.toml: fps: must be a number in (0, 1000]"},
        {"fps = 10\n" + frame + "counter = nan\n", "manifest.toml: frame[0].counter: must be an integer"},
        {"fps = 10\n" + frame + "counter = 2.5\n", "manifest.toml: frame[0].counter: must be an integer"},
        {"fps = 10\n" + frame + "counter = -1\n", "manifest.toml: frame[0].counter: must be an integer"},
        {"fps = 10\n[[frame]]\nfile = \"f0.png\"\nslot = nan\n", "manifest.toml: frame[0].slot: must be 0 (H) or 1 (H-bar)"},
        {"fps = 10\n[[frame]]\nfile = \"f0.png\"\nslot = 1.0\n", "manifest.toml: frame[0].slot: must be 0 (H) or 1 (H-bar)"},
        {"fps = 10\n" + frame + "slott = 1\n", "manifest.toml: frame[0].slott: unknown key"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.manifest);
        write_text(d / "manifest.toml", c.manifest);
        std::string err;
        CHECK_FALSE(ReplayCamera::open(d.path.string(), err));
        CHECK(err.find(c.expect) != std::string::npos);
        CHECK(err.find('\n') == std::string::npos);
    }
    write_text(d / "manifest.toml", "fps = 10\n" + frame + "counter = 4294967295\n");
    std::string err;
    CHECK(ReplayCamera::open(d.path.string(), err));
}
