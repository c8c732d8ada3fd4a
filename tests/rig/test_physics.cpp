// SPDX-License-Identifier: MIT
// Renderer physics on cases with known answers: shadow widths, neutral light, shadow hues, additivity.
#include "card_scene.hpp"
#include "rfcam/pipeline/hsv.hpp"
#include "rfcam/rig/patterns.hpp"

#include <cmath>
#include <doctest/doctest.h>

using namespace rfcam;
using namespace rfcam::sim;

namespace {

constexpr int kW = 320, kH = 240, kX0 = 100, kX1 = 220, kY0 = 70, kY1 = 170;
constexpr float kZCard = 400.0f, kZWall = 600.0f;

/// The shadow length f * r * (1/Z_card - 1/Z_wall), in pixels along the LED direction.
double shadow_len_px(const Scene& s, double radius_mm) {
    return s.camera.focal_px * radius_mm * (1.0 / kZCard - 1.0 / kZWall);
}

Hsv hsv_at(const ColorImage& im, int x, int y) {
    const std::uint8_t* p = im.pixels.data() + (static_cast<std::size_t>(y) * im.width + x) * 3;
    return rgb_to_hsv(p[0] / 255.0f, p[1] / 255.0f, p[2] / 255.0f);
}

std::array<int, 3> rgb_at(const ColorImage& im, int x, int y) {
    const std::uint8_t* p = im.pixels.data() + (static_cast<std::size_t>(y) * im.width + x) * 3;
    return {p[0], p[1], p[2]};
}

ColorImage shot(VirtualRig& rig, const std::vector<float>& duty, std::uint64_t seed = 1) {
    ColorImage im;
    FrameRequest r;
    r.duty = duty;
    r.noise_seed = seed;
    REQUIRE(rig.render(r, im).empty());
    return im;
}

} // namespace

TEST_CASE("a card's shadow is f*r*(1/Z1 - 1/Z2) long, on the side away from the LED") {
    const Scene s = test::card_scene(kW, kH, kX0, kX1, kY0, kY1, kZCard, kZWall);
    for (double radius : {20.0, 30.0}) {
        CAPTURE(radius);
        const RingModel ring = RingModel::regular(8, radius);
        LightModel light;
        SensorModel sensor;
        test::clean(light, sensor);
        VirtualRig rig;
        REQUIRE(rig.setup(s, ring, light, sensor).empty());
        const double len = shadow_len_px(s, radius); // 5.87 and 8.8 px: never an integer
        // Pixel centers at distances 1 .. len beyond the last card pixel are shadowed.
        const int expected = static_cast<int>(std::ceil(len)) - 1;
        const int y = (kY0 + kY1) / 2;
        // LED 4 (180 deg, left of the lens): shadow right of the card.
        const auto& left_led = rig.shadow_masks()[4];
        int n = 0;
        for (int x = kX1 + 1; x < kW; ++x) n += left_led.at(x, y);
        CHECK(n == expected);
        CHECK(left_led.at(kX1 + 1, y) == 1);
        CHECK(left_led.at(kX1 + expected, y) == 1);
        CHECK(left_led.at(kX1 + expected + 1, y) == 0);
        for (int x = 0; x < kX0; ++x) CHECK(left_led.at(x, y) == 0); // nothing on the LED's side
        // LED 0 (0 deg): shadow left of the card.
        n = 0;
        for (int x = 0; x < kX0; ++x) n += rig.shadow_masks()[0].at(x, y);
        CHECK(n == expected);
        // LED 2 (90 deg, below the lens in image axes): shadow above the card.
        n = 0;
        for (int yy = 0; yy < kY0; ++yy) n += rig.shadow_masks()[2].at((kX0 + kX1) / 2, yy);
        CHECK(n == expected);
        // The card itself is lit by every LED.
        for (const auto& m : rig.shadow_masks()) CHECK(m.at((kX0 + kX1) / 2, y) == 0);

        // The same in the rendered flash image of LED 4: dark, then lit.
        const ColorImage f4 = shot(rig, duty_flash(ring.rig, 4));
        int dark = 0;
        for (int x = kX1 + 1; x < kX1 + 20; ++x) dark += rgb_at(f4, x, y)[1] < 3;
        CHECK(dark == expected);
        CHECK(rgb_at(f4, kX1 + expected + 2, y)[1] > 10);
    }
}

TEST_CASE("the 8-LED ring's hues sum to gray: non-shadow regions are neutral in M1, M2 and white") {
    const Rig rig8 = Rig::regular(8);
    const auto m1 = duty_m1(rig8), m2 = duty_m2(rig8);
    double s1[3] = {0, 0, 0}, s2[3] = {0, 0, 0};
    for (int i = 0; i < 8; ++i)
        for (int c = 0; c < 3; ++c) s1[c] += m1[static_cast<std::size_t>(3 * i + c)], s2[c] += m2[static_cast<std::size_t>(3 * i + c)];
    for (int c = 0; c < 3; ++c) {
        CHECK(s1[c] == doctest::Approx(4.0));
        CHECK(s2[c] == doctest::Approx(4.0));
    }
    for (float d : duty_white(rig8)) CHECK(d == doctest::Approx(0.5));

    const Scene s = test::card_scene(kW, kH, kX0, kX1, kY0, kY1, kZCard, kZWall);
    for (bool far_field : {true, false}) {
        CAPTURE(far_field);
        LightModel light;
        SensorModel sensor;
        test::clean(light, sensor);
        light.far_field = far_field;
        VirtualRig rig;
        REQUIRE(rig.setup(s, RingModel::regular(8), light, sensor).empty());
        for (const auto& duty : {m1, m2, duty_white(rig8)}) {
            const ColorImage im = shot(rig, duty);
            // On the axis every LED is equally far (and everywhere in the far
            // field): gray to the code value.
            std::vector<std::pair<int, int>> gray_at{{160, 120}, {159, 119}};
            if (far_field) gray_at.insert(gray_at.end(), {{kX0 + 3, kY0 + 3}, {kX1 - 3, kY1 - 3}, {5, 5}, {314, 234}});
            for (auto [x, y] : gray_at) {
                CAPTURE(x);
                CAPTURE(y);
                const auto c = rgb_at(im, x, y);
                CHECK(std::abs(c[0] - c[1]) <= 1);
                CHECK(std::abs(c[1] - c[2]) <= 1);
                CHECK(c[1] > 30);
            }
            // Off axis, a near ring lights a point more from its nearer LEDs:
            // a slight tint, far below a shadow's saturation.
            for (auto [x, y] : {std::pair{kX0 + 3, kY0 + 3}, {5, 5}, {314, 234}}) CHECK(hsv_at(im, x, y).s < 0.12f);
        }
    }
}

TEST_CASE("a shadow takes the hue of the LEDs on its side (the half the occluder does not hide)") {
    const Scene s = test::card_scene(kW, kH, kX0, kX1, kY0, kY1, kZCard, kZWall);
    LightModel light;
    SensorModel sensor;
    test::clean(light, sensor);
    const RingModel ring = RingModel::regular(8);
    VirtualRig rig;
    REQUIRE(rig.setup(s, ring, light, sensor).empty());
    const ColorImage m1 = shot(rig, duty_m1(ring.rig)), m2 = shot(rig, duty_m2(ring.rig));
    const int cx = (kX0 + kX1) / 2, cy = (kY0 + kY1) / 2;
    struct Case {
        int x, y;
        int led; // the LED on the shadow's side: the edge's outward normal
    };
    // Two pixels beyond each edge of the card (inside the band hidden from three LEDs).
    for (const Case& c : {Case{kX1 + 2, cy, 0}, Case{cx, kY1 + 2, 2}, Case{kX0 - 2, cy, 4}, Case{cx, kY0 - 2, 6}}) {
        CAPTURE(c.led);
        const double hue = ring.rig.leds[static_cast<std::size_t>(c.led)].hue_deg;
        const Hsv a = hsv_at(m1, c.x, c.y), b = hsv_at(m2, c.x, c.y);
        CHECK(angle_distance_deg(a.h, hue) < 8.0);
        CHECK(angle_distance_deg(b.h, hue + 180.0) < 8.0);
        CHECK(a.s > 0.4f);
        CHECK(b.s > 0.4f);
        // Equation 1: complementary shadow colors are far apart on the hue-saturation plane.
        const HsPoint pa = hs_point(a), pb = hs_point(b);
        CHECK(std::hypot(pa.x - pb.x, pa.y - pb.y) > 0.8);
    }
    // Non-shadow: near the center of the hue-saturation plane.
    CHECK(hsv_at(m1, cx, cy).s < 0.03f);
    CHECK(hsv_at(m1, 10, 10).s < 0.12f); // the near ring's slight off-axis tint
}

TEST_CASE("additivity: M1 is the sum of single-LED renders tinted by their colors") {
    const Scene s = test::card_scene(kW, kH, kX0, kX1, kY0, kY1, kZCard, kZWall);
    const RingModel ring = RingModel::regular(8);
    VirtualRig rig;
    // Ambient, noise, blur: the defaults; linear output, so that frames add.
    SensorModel linear;
    linear.tone = ToneCurve::Linear;
    REQUIRE(rig.setup(s, ring, LightModel{}, linear).empty());
    const auto m1 = duty_m1(ring.rig);

    SUBCASE("exactly, in the linear signal") {
        std::array<Plane<float>, 3> all, one, amb;
        FrameRequest r;
        r.duty = m1;
        REQUIRE(rig.render_linear(r, all).empty());
        const auto off = duty_off(ring.rig);
        r.duty = off;
        REQUIRE(rig.render_linear(r, amb).empty());
        std::array<Plane<float>, 3> sum = amb;
        for (int i = 0; i < 8; ++i) {
            std::vector<float> d = off;
            for (int c = 0; c < 3; ++c) d[static_cast<std::size_t>(3 * i + c)] = m1[static_cast<std::size_t>(3 * i + c)];
            r.duty = d;
            REQUIRE(rig.render_linear(r, one).empty());
            for (std::size_t c = 0; c < 3; ++c)
                for (int y = 0; y < kH; ++y)
                    for (int x = 0; x < kW; ++x) sum[c].at(x, y) += one[c].at(x, y) - amb[c].at(x, y);
        }
        double worst = 0.0;
        for (std::size_t c = 0; c < 3; ++c)
            for (int y = 0; y < kH; ++y)
                for (int x = 0; x < kW; ++x) worst = std::max(worst, double(std::abs(sum[c].at(x, y) - all[c].at(x, y))));
        CHECK(worst < 1e-5);
    }
    SUBCASE("within noise, in 8-bit images: M1 = A + sum_i color_i * (flash_i - A)") {
        const ColorImage im1 = shot(rig, m1, 11), amb = shot(rig, duty_off(ring.rig), 12);
        std::vector<ColorImage> flashes;
        for (int i = 0; i < 8; ++i) flashes.push_back(shot(rig, duty_flash(ring.rig, i), 20 + static_cast<std::uint64_t>(i)));
        double bias = 0.0, abs_err = 0.0;
        int n = 0;
        for (int y = 0; y < kH; ++y)
            for (int x = 0; x < kW; ++x)
                for (int c = 0; c < 3; ++c) {
                    double pred = rgb_at(amb, x, y)[static_cast<std::size_t>(c)];
                    for (int i = 0; i < 8; ++i)
                        pred += double(m1[static_cast<std::size_t>(3 * i + c)]) *
                                double(rgb_at(flashes[static_cast<std::size_t>(i)], x, y)[static_cast<std::size_t>(c)] -
                                       rgb_at(amb, x, y)[static_cast<std::size_t>(c)]);
                    const double e = rgb_at(im1, x, y)[static_cast<std::size_t>(c)] - pred;
                    bias += e, abs_err += std::abs(e), ++n;
                }
        CHECK(std::abs(bias / n) < 0.5); // no systematic difference
        CHECK(abs_err / n < 3.0);        // only the noise of ten images
    }
}

TEST_CASE("LED responses: ideal by default, spread is plain data the renderer obeys") {
    RingModel ring = RingModel::regular(8);
    const float duty[3] = {0.25f, 0.5f, 1.0f};
    const auto ideal = ring.response_of(3).emit(duty);
    CHECK(ideal[0] == doctest::Approx(0.25));
    CHECK(ideal[1] == doctest::Approx(0.5));
    CHECK(ideal[2] == doctest::Approx(1.0));
    ring.randomize_response(0.1, 7);
    REQUIRE(ring.response.size() == 8);
    CHECK_FALSE(ring.response[0].is_ideal());
    const LedResponse& r = ring.response[2];
    const auto e = r.emit(duty);
    for (std::size_t c = 0; c < 3; ++c) {
        double want = 0.0;
        for (std::size_t k = 0; k < 3; ++k) want += r.crosstalk[c][k] * r.gain[k] * std::max(0.0f, duty[k] - r.offset[k]);
        CHECK(e[c] == doctest::Approx(want));
    }
    // Same seed, same LEDs; another seed, other LEDs.
    RingModel again = RingModel::regular(8), other = RingModel::regular(8);
    again.randomize_response(0.1, 7);
    other.randomize_response(0.1, 8);
    CHECK(again.response[5].gain == ring.response[5].gain);
    CHECK(other.response[5].gain != ring.response[5].gain);
}

TEST_CASE("Feris RGB rig: LEDs at 0, 135, 225 with hues 0, 120, 240 - M1 is pure R, G, B - white is equal") {
    const RingModel f = RingModel::feris_rgb();
    REQUIRE(f.rig.size() == 3);
    CHECK(f.rig.leds[1].angle_deg == 135.0);
    CHECK(f.rig.leds[2].hue_deg == 240.0);
    const auto m1 = duty_m1(f.rig);
    const std::vector<float> rgb{1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (std::size_t i = 0; i < 9; ++i) CHECK(m1[i] == doctest::Approx(rgb[i]));
    for (float d : duty_white(f.rig)) CHECK(d == doctest::Approx(1.0 / 3.0));
}

TEST_CASE("frames are reproducible from the noise seed, and rendering reuses the output buffer") {
    const Scene s = test::card_scene(96, 72, 30, 60, 20, 50, kZCard, kZWall);
    const RingModel ring = RingModel::regular(8);
    VirtualRig rig;
    REQUIRE(rig.setup(s, ring, LightModel{}, SensorModel{}).empty());
    const auto m1 = duty_m1(ring.rig);
    const ColorImage a = shot(rig, m1, 5), b = shot(rig, m1, 5), c = shot(rig, m1, 6);
    CHECK(a.pixels == b.pixels);
    CHECK(a.pixels != c.pixels);
    ColorImage out;
    FrameRequest r;
    r.duty = m1;
    REQUIRE(rig.render(r, out).empty());
    const std::uint8_t* before = out.pixels.data();
    REQUIRE(rig.render(r, out).empty());
    CHECK(out.pixels.data() == before);
    // Bad requests are errors, not crashes.
    r.duty = std::span<const float>(m1.data(), 5);
    CHECK_FALSE(rig.render(r, out).empty());
}

TEST_CASE("exposure and duty integrate as on-time") {
    const Scene s = test::card_scene(96, 72, 30, 60, 20, 50, kZCard, kZWall);
    const RingModel ring = RingModel::regular(4);
    LightModel light;
    SensorModel sensor;
    test::clean(light, sensor);
    sensor.auto_exposure = false;
    sensor.exposure_ms = 4.0;
    VirtualRig rig;
    REQUIRE(rig.setup(s, ring, light, sensor).empty());
    std::array<Plane<float>, 3> full, half, short_flash;
    auto w = duty_white(ring.rig);
    FrameRequest r;
    r.duty = w;
    REQUIRE(rig.render_linear(r, full).empty());
    for (float& d : w) d *= 0.5f;
    REQUIRE(rig.render_linear(r, half).empty());
    CHECK(half[1].at(5, 5) == doctest::Approx(0.5 * full[1].at(5, 5)));
    const auto w2 = duty_white(ring.rig);
    r.duty = w2;
    r.flash_ms = 1.0; // a quarter of the exposure
    REQUIRE(rig.render_linear(r, short_flash).empty());
    CHECK(short_flash[1].at(5, 5) == doctest::Approx(0.25 * full[1].at(5, 5)));
}
