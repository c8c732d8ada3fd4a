// SPDX-License-Identifier: MIT
// Drivers: libcamera frame handling on buffers made here and its no-camera error; GPIO sim and absent chips.
#include "rfcam/camera/frame_format.hpp"
#include "rfcam/camera/virtual_rig_camera.hpp"
#include "rfcam/gpio/sim_gpio_chip.hpp"
#include "rfcam/rig/patterns.hpp"
#ifdef RFCAM_HAVE_LIBCAMERA
#include "rfcam/camera/libcamera_camera.hpp"
#endif
#ifdef RFCAM_HAVE_GPIOD
#include "rfcam/gpio/gpiod_chip.hpp"
#endif

#include <doctest/doctest.h>

#include <cerrno>
#include <vector>

using namespace rfcam;
using namespace rfcam::camera;

TEST_CASE("frame format: RGB888 is viewed in place as BGR with its stride") {
    const int w = 5, h = 3;
    const std::size_t stride = 20; // padded rows, as a V4L2 driver may give
    std::vector<std::uint8_t> buf(stride * h, 0xEE);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            buf[y * stride + 3 * x + 0] = static_cast<std::uint8_t>(10 + x); // B
            buf[y * stride + 3 * x + 1] = static_cast<std::uint8_t>(20 + y); // G
            buf[y * stride + 3 * x + 2] = 30;                                // R
        }
    MappedPlane p{buf.data(), buf.size(), w, h, stride, PixelLayout::RGB888};
    ColorImage scratch;
    ColorView v;
    REQUIRE(view_frame(p, scratch, v) == "");
    CHECK(v.data == buf.data());
    CHECK(v.order == ChannelOrder::BGR);
    std::uint8_t r, g, b;
    v.rgb(4, 2, r, g, b);
    CHECK(r == 30);
    CHECK(g == 22);
    CHECK(b == 14);
}

TEST_CASE("frame format: XRGB8888 is repacked to RGB - short buffers and bad strides are errors") {
    const int w = 3, h = 2;
    std::vector<std::uint8_t> buf(static_cast<std::size_t>(w) * h * 4);
    for (int i = 0; i < w * h; ++i) {
        buf[4 * i] = 1;     // B
        buf[4 * i + 1] = 2; // G
        buf[4 * i + 2] = 3; // R
        buf[4 * i + 3] = 0xFF;
    }
    MappedPlane p{buf.data(), buf.size(), w, h, static_cast<std::size_t>(w) * 4, PixelLayout::XRGB8888};
    ColorImage scratch;
    ColorView v;
    REQUIRE(view_frame(p, scratch, v) == "");
    CHECK(v.order == ChannelOrder::RGB);
    CHECK(v.row(1)[3 * 2] == 3);
    CHECK(v.row(1)[3 * 2 + 2] == 1);
    p.length = buf.size() - 1;
    CHECK(view_frame(p, scratch, v).find("buffer holds") == 0);
    p.length = buf.size();
    p.stride = 8;
    CHECK(view_frame(p, scratch, v).find("stride 8 is less than a row") == 0);
    PixelLayout l;
    CHECK(parse_pixel_layout("XRGB8888", l));
    CHECK_FALSE(parse_pixel_layout("YUYV", l));
}

#ifdef RFCAM_HAVE_LIBCAMERA
TEST_CASE("libcamera: with no camera - start fails naming what it looked for") {
    StreamConfig sc;
    sc.width = 640;
    sc.height = 480;
    {
        LibcameraCamera cam(sc);
        const int r = cam.start();
        if (r == 0) {
            MESSAGE("a camera is present on this machine: nothing to check");
            return;
        }
        CHECK(r == -ENODEV);
        CHECK(cam.error().find("no camera found: looked for the first camera") != std::string::npos);
    }
    sc.camera_id = "/base/soc/i2c0mux/i2c@1/imx296@1a";
    LibcameraCamera named(sc);
    CHECK(named.start() == -ENODEV);
    CHECK(named.error().find("no camera with id '/base/soc/i2c0mux/i2c@1/imx296@1a'") != std::string::npos);
    sc.pixel_format = "NV12";
    LibcameraCamera bad(sc);
    CHECK(bad.start() == -EINVAL);
    CHECK(LibcameraCamera::frame_duration_us(30.0) == 33333);
}
#endif

TEST_CASE("gpio sim: outputs - edge events with timestamps - errors") {
    gpio::SimGpioChip chip(8);
    std::vector<std::pair<unsigned, bool>> seen;
    chip.on_output([&](unsigned l, bool v) { seen.emplace_back(l, v); });
    REQUIRE(chip.request_output(3, false) == 0);
    REQUIRE(chip.set_value(3, true) == 0);
    CHECK(chip.value(3));
    CHECK(seen.size() == 2);
    CHECK(chip.request_output(3, false) == -EBUSY);
    CHECK(chip.request_output(9, false) == -EINVAL);
    CHECK(chip.set_value(4, true) == -EINVAL);
    gpio::GpioEvent ev;
    CHECK(chip.wait_event(ev, 0) == -EINVAL); // no event line yet
    REQUIRE(chip.request_events(5) == 0);
    CHECK(chip.wait_event(ev, 10) == 0);
    chip.inject_edge(5, true, 123456789);
    chip.inject_edge(6, true, 1); // not requested: ignored
    REQUIRE(chip.wait_event(ev, 10) == 1);
    CHECK(ev.line == 5);
    CHECK(ev.rising);
    CHECK(ev.timestamp_ns == 123456789);
    CHECK(chip.wait_event(ev, 10) == 0);
}

#ifdef RFCAM_HAVE_GPIOD
TEST_CASE("gpiod: an absent chip fails clearly - naming the device") {
    gpio::GpiodChip chip;
    CHECK(chip.open("gpiochip97") == -ENOENT);
    CHECK(chip.error().find("/dev/gpiochip97 does not exist") != std::string::npos);
    CHECK(chip.request_output(0, false) < 0);
}
#endif

TEST_CASE("virtual rig: a frame's truth is the pattern whose light it holds") {
    const Rig rig = Rig::regular(8);
    const auto m1 = sim::duty_m1(rig), m2 = sim::duty_m2(rig);
    CHECK(VirtualRigCamera::classify(m1, m1, m2) == TruthPattern::M1);
    CHECK(VirtualRigCamera::classify(m2, m1, m2) == TruthPattern::M2);
    std::vector<float> mixed = m1;
    mixed[0] = 0.5f * (m1[0] + m2[0]) + 0.2f;
    CHECK(VirtualRigCamera::classify(mixed, m1, m2) == TruthPattern::None);
    CHECK(VirtualRigCamera::classify(std::vector<float>(m1.size(), 0.0f), m1, m2) == TruthPattern::None);
}
