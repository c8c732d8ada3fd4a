// SPDX-License-Identifier: MIT
// `rfcam extract` end to end: every method on files, and every bad-input path.
#include "image_io.hpp"
#include "pipeline/synthetic.hpp"
#include "run_tool.hpp"

#include <doctest/doctest.h>

using namespace rfcam;
using namespace rfcam::test;

namespace {

/// Writes a square scene's images for `rig` into `dir` (m1, m2, flash_i, ambient, white).
void write_scene(const TempDir& dir, const Rig& rig, int w = 160, int h = 120) {
    SceneSpec s;
    s.width = w;
    s.height = h;
    s.occluder = Polygon::regular({w / 2.0 + 0.3, h / 2.0 + 0.3}, h / 4.0, 8, 0.0);
    s.ambient = 0.05;
    REQUIRE(save_color_png(dir / "m1.png", render(s, rig, 0.0)).empty());
    REQUIRE(save_color_png(dir / "m2.png", render(s, rig, 180.0)).empty());
    REQUIRE(save_color_png(dir / "white.png", render(s, rig, 0.0, -1, true)).empty());
    REQUIRE(save_color_png(dir / "ambient.png", render(s, rig, 0.0, -1, false, true)).empty());
    for (int i = 0; i < rig.size(); ++i)
        REQUIRE(save_color_png(dir / ("flash_" + std::to_string(i) + ".png"), render(s, rig, 0.0, i)).empty());
}

std::string flashes(const TempDir& d, int n) {
    std::string a;
    for (int i = 0; i < n; ++i) a += " --flash " + (d / ("flash_" + std::to_string(i) + ".png"));
    return a;
}

/// Label histogram of a label PNG.
std::vector<int> histogram(const std::string& path) {
    Plane<std::uint8_t> p;
    REQUIRE(load_gray_image(path, p).empty());
    std::vector<int> h(256, 0);
    for (int y = 0; y < p.height(); ++y)
        for (int x = 0; x < p.width(); ++x) ++h[p.at(x, y)];
    return h;
}

const std::string kRig8 = std::string(RFCAM_SOURCE_DIR) + "/config/rig-8.toml";

} // namespace

TEST_CASE("every method runs on files and writes a label map") {
    TempDir d;
    write_scene(d, Rig::regular(8));
    const std::string m1 = d / "m1.png", m2 = d / "m2.png";
    SUBCASE("two-shot finds all 8 orientations and writes the picture") {
        auto r = run_tool("extract --rig " + kRig8 + " --method two-shot --m1 " + m1 + " --m2 " + m2 +
                          " --out " + (d / "l.png") + " --vis " + (d / "v.png") + " --confidence " + (d / "c.png"));
        REQUIRE_MESSAGE(r.exit_code == 0, r.output);
        const auto h = histogram(d / "l.png");
        for (int k = 1; k <= 8; ++k) CHECK(h[static_cast<std::size_t>(k)] >= 5);
        for (int k = 9; k < 256; ++k) CHECK(h[static_cast<std::size_t>(k)] == 0);
        ColorImage vis;
        REQUIRE(load_color_image(d / "v.png", vis).empty());
        CHECK(vis.width == 160);
        Plane<std::uint8_t> c;
        CHECK(load_gray_image(d / "c.png", c).empty());
    }
    SUBCASE("single-shot") {
        auto r = run_tool("extract --rig " + kRig8 + " --method single-shot --m1 " + m1 + " --out " + (d / "l.png"));
        REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    }
    SUBCASE("conventional with and without ambient") {
        auto r = run_tool("extract --rig " + kRig8 + " --method conventional" + flashes(d, 8) + " --ambient " +
                          (d / "ambient.png") + " --out " + (d / "l.png"));
        REQUIRE_MESSAGE(r.exit_code == 0, r.output);
        int total = 0;
        const auto h = histogram(d / "l.png");
        for (int k = 1; k <= 8; ++k) total += h[static_cast<std::size_t>(k)];
        CHECK(total > 100);
        r = run_tool("extract --rig " + kRig8 + " --method conventional" + flashes(d, 8) + " --out " + (d / "l.png"));
        CHECK(r.exit_code == 0);
    }
    SUBCASE("canny needs no rig and labels 255") {
        auto r = run_tool("extract --method canny --m1 " + m1 + " --out " + (d / "l.png"));
        REQUIRE_MESSAGE(r.exit_code == 0, r.output);
        const auto h = histogram(d / "l.png");
        CHECK(h[255] > 100);
        CHECK(h[0] + h[255] == 160 * 120);
    }
}

TEST_CASE("feris runs on a 3-LED RGB rig") {
    TempDir d;
    Rig rig;
    rig.leds = {{0, 0}, {135, 120}, {225, 240}};
    write_scene(d, rig);
    write_text(d / "rig3.toml", "[[led]]\nangle_deg = 0\nhue_deg = 0\n[[led]]\nangle_deg = 135\nhue_deg = 120\n"
                                "[[led]]\nangle_deg = 225\nhue_deg = 240\n");
    auto r = run_tool("extract --rig " + (d / "rig3.toml") + " --method feris --m1 " + (d / "m1.png") +
                      " --white " + (d / "white.png") + " --out " + (d / "l.png"));
    REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    const auto h = histogram(d / "l.png");
    CHECK(h[1] + h[2] + h[3] > 50);
    // The 8-LED rig is refused for feris, naming the rig file.
    r = run_tool("extract --rig " + kRig8 + " --method feris --m1 " + (d / "m1.png") + " --white " +
                 (d / "white.png") + " --out " + (d / "l.png"));
    CHECK(r.exit_code == 2);
    CHECK(r.output.find("rig-8.toml: feris needs") != std::string::npos);
}

TEST_CASE("the extractor accepts 450x375 up to 1280x960") {
    for (auto [w, h] : {std::pair{450, 375}, std::pair{1280, 960}}) {
        CAPTURE(w);
        TempDir d;
        write_scene(d, Rig::regular(8), w, h);
        auto r = run_tool("extract --rig " + kRig8 + " --method two-shot --m1 " + (d / "m1.png") + " --m2 " +
                          (d / "m2.png") + " --out " + (d / "l.png"));
        REQUIRE_MESSAGE(r.exit_code == 0, r.output);
        Plane<std::uint8_t> l;
        REQUIRE(load_gray_image(d / "l.png", l).empty());
        CHECK(l.width() == w);
        CHECK(l.height() == h);
    }
}

TEST_CASE("bad input: one line naming the file and the problem, exit code 2") {
    TempDir d;
    write_scene(d, Rig::regular(8));
    const std::string m1 = d / "m1.png", m2 = d / "m2.png", out = d / "l.png";
    write_text(d / "junk.png", std::string("\x89PNG\r\n\x1a\n") + std::string(200, 'x'));
    write_text(d / "text.png", "hello, not an image");
    write_text(d / "empty.png", "");
    write_text(d / "badkey.toml", "bogus = 1\n[[led]]\nangle_deg = 0\nhue_deg = 0\n[[led]]\nangle_deg = 180\n"
                                  "hue_deg = 180\n");
    write_text(d / "badval.toml", "[[led]]\nangle_deg = 0\nhue_deg = 0\n[[led]]\nangle_deg = 180\nhue_deg = 180\n"
                                  "[extractor.two_shot]\nhue_tolerance_deg = 500\n");
    {
        SceneSpec s;
        s.width = 100;
        s.height = 80;
        s.occluder = Polygon::regular({50, 40}, 20, 4, 0);
        REQUIRE(save_color_png(d / "small.png", render(s, Rig::regular(8), 180.0)).empty());
    }
    struct Case {
        std::string args, expect;
    } cases[] = {
        {"--rig " + kRig8 + " --method two-shot --m1 " + m1 + " --m2 /nonexistent.png --out " + out,
         "/nonexistent.png: cannot open"},
        {"--rig " + kRig8 + " --method two-shot --m1 " + (d / "junk.png") + " --m2 " + m2 + " --out " + out,
         "junk.png: corrupt or truncated PNG"},
        {"--rig " + kRig8 + " --method two-shot --m1 " + (d / "text.png") + " --m2 " + m2 + " --out " + out,
         "text.png: not a PNG"},
        {"--rig " + kRig8 + " --method two-shot --m1 " + (d / "empty.png") + " --m2 " + m2 + " --out " + out,
         "empty.png: empty file"},
        {"--rig " + kRig8 + " --method two-shot --m1 " + m1 + " --m2 " + (d / "small.png") + " --out " + out,
         "small.png: size 100x80 differs from"},
        {"--rig " + (d / "badkey.toml") + " --method two-shot --m1 " + m1 + " --m2 " + m2 + " --out " + out,
         "badkey.toml: unknown key 'bogus'"},
        {"--rig " + (d / "badval.toml") + " --method two-shot --m1 " + m1 + " --m2 " + m2 + " --out " + out,
         "badval.toml: extractor.two_shot.hue_tolerance_deg: 500 is out of range"},
        {"--rig /nonexistent.toml --method two-shot --m1 " + m1 + " --m2 " + m2 + " --out " + out,
         "/nonexistent.toml: cannot open rig file"},
        {"--rig " + kRig8 + " --method three-shot --m1 " + m1 + " --out " + out, "unknown method 'three-shot'"},
        {"--rig " + kRig8 + " --method two-shot --m1 " + m1 + " --out " + out, "two-shot needs --m2"},
        {"--method two-shot --m1 " + m1 + " --m2 " + m2 + " --out " + out, "needs --rig"},
        {"--rig " + kRig8 + " --method single-shot --m1 " + m1 + " --m2 " + m2 + " --out " + out,
         "--m2 is not used by --method single-shot"},
        {"--rig " + kRig8 + " --method conventional" + flashes(d, 3) + " --out " + out, "8 LEDs but 3 --flash"},
        {"--rig " + kRig8 + " --method two-shot --m1 " + m1 + " --m2 " + m2 + " --out /nonexistent/dir/l.png",
         "/nonexistent/dir/l.png: cannot create"},
        {"--rig " + kRig8 + " --method two-shot --m1 " + m1 + " --m2 " + m2, "--out is required"},
        {"--rig " + kRig8 + " --method two-shot --m1 " + m1 + " --m2 " + m2 + " --out " + out + " --bogus", "bogus"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.args);
        const ToolResult r = run_tool("extract " + c.args);
        CHECK(r.exit_code == 2);
        CHECK(r.output.find(c.expect) != std::string::npos);
        CHECK(r.output.find('\n') == r.output.size() - 1); // one line
    }
}

TEST_CASE("a corrupt BMP: one line from rfcam, none from OpenCV, exit code 2") {
    TempDir d;
    write_scene(d, Rig::regular(8));
    // A BMP header promising 64x64 at 24 bits with the pixel data cut off, and a
    // "BM" followed by garbage (OpenCV's BMP reader fails on its header).
    std::string truncated = "BM";
    auto u32 = [&](std::uint32_t v) {
        for (int i = 0; i < 4; ++i) truncated += static_cast<char>((v >> (8 * i)) & 0xFF);
    };
    auto u16 = [&](std::uint16_t v) {
        truncated += static_cast<char>(v & 0xFF);
        truncated += static_cast<char>(v >> 8);
    };
    u32(54 + 64 * 64 * 3), u32(0), u32(54);           // file size, reserved, pixel offset
    u32(40), u32(64), u32(64), u16(1), u16(24), u32(0); // BITMAPINFOHEADER: 64x64, 24 bits, BI_RGB
    u32(0), u32(0), u32(0), u32(0), u32(0);
    truncated += std::string(10, '\0');
    write_text(d / "truncated.bmp", truncated);
    write_text(d / "garbage.bmp", "BM" + std::string(60, '\xff'));
    for (const char* name : {"truncated.bmp", "garbage.bmp"}) {
        CAPTURE(name);
        const ToolResult r = run_tool("extract --rig " + kRig8 + " --method two-shot --m1 " + (d / name) + " --m2 " +
                                      (d / "m2.png") + " --out " + (d / "l.png"));
        CHECK(r.exit_code == 2);
        CHECK(r.output == "rfcam extract: " + (d / name) + ": not a PNG (or other readable image)\n");
        CHECK(r.output.find("imdecode") == std::string::npos);
    }
}
