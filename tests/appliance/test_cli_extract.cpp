// SPDX-License-Identifier: MIT
// `rfcam extract` end to end: every method on files, and every bad-input path.
#include "edge_score.hpp"
#include "image_io.hpp"
#include "image_io_cv.hpp"
#include "pipeline/synthetic.hpp"
#include "rig_file.hpp"
#include "run_tool.hpp"

#include <doctest/doctest.h>
#include <opencv2/core.hpp>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <span>
#include <sstream>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace rfcam;
using namespace rfcam::test;

namespace {

/// Writes a square scene's images for `rig` into `dir` (m1, m2, flash_i, ambient, white; with
/// `pair_only`, m1 and m2 alone).
void write_scene(const TempDir& dir, const Rig& rig, int w = 160, int h = 120, bool pair_only = false) {
    SceneSpec s;
    s.width = w;
    s.height = h;
    s.occluder = Polygon::regular({w / 2.0 + 0.3, h / 2.0 + 0.3}, h / 4.0, 8, 0.0);
    s.ambient = 0.05;
    REQUIRE(save_color_png(dir / "m1.png", render(s, rig, 0.0)).empty());
    REQUIRE(save_color_png(dir / "m2.png", render(s, rig, 180.0)).empty());
    if (pair_only) return;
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
        write_scene(d, Rig::regular(8), w, h, true);
        auto r = run_tool("extract --rig " + kRig8 + " --method two-shot --m1 " + (d / "m1.png") + " --m2 " +
                          (d / "m2.png") + " --out " + (d / "l.png"));
        REQUIRE_MESSAGE(r.exit_code == 0, r.output);
        Plane<std::uint8_t> l;
        REQUIRE(load_gray_image(d / "l.png", l).empty());
        CHECK(l.width() == w);
        CHECK(l.height() == h);
    }
}

namespace {

std::string read_file_text(const std::string& path) {
    std::ifstream f(path);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

/// Each bad invocation: exit code 2 and one line that says `expect`.
struct BadCase {
    std::string args, expect;
};
void check_one_line_errors(std::span<const BadCase> cases) {
    for (const BadCase& c : cases) {
        CAPTURE(c.args);
        const ToolResult r = run_tool("extract " + c.args);
        CHECK(r.exit_code == 2);
        CHECK(r.output.find(c.expect) != std::string::npos);
        CHECK(r.output.find('\n') == r.output.size() - 1); // one line
    }
}

int edge_pixels(const std::string& path) {
    const auto h = histogram(path);
    int n = 0;
    for (int k = 1; k < 256; ++k) n += h[static_cast<std::size_t>(k)];
    return n;
}

} // namespace

TEST_CASE("rfcam extract runs the fast path, --reference the reference: the same label map and confidence") {
    TempDir d;
    write_scene(d, Rig::regular(8), 160, 120, true);
    for (const std::string method : {"two-shot", "two-shot-paper", "single-shot"}) {
        CAPTURE(method);
        const std::string m2 = method == "single-shot" ? "" : " --m2 " + (d / "m2.png");
        std::string out[2];
        for (int ref = 0; ref < 2; ++ref) {
            const std::string tag = method + (ref ? "-ref" : "-fast");
            auto r = run_tool("extract --rig " + kRig8 + " --method " + method + " --m1 " + (d / "m1.png") + m2 +
                              " --out " + (d / (tag + ".png")) + " --confidence " +
                              (d / (tag + "-conf.png")) + (ref ? " --reference" : ""));
            REQUIRE_MESSAGE(r.exit_code == 0, r.output);
            Plane<std::uint8_t> l, c;
            REQUIRE(load_gray_image(d / (tag + ".png"), l).empty());
            REQUIRE(load_gray_image(d / (tag + "-conf.png"), c).empty());
            out[ref].assign(l.data(), l.data() + l.width() * l.height());
            out[ref].append(c.data(), c.data() + c.width() * c.height());
        }
        CHECK(out[0] == out[1]);
        if (method == "two-shot") CHECK(edge_pixels(d / "two-shot-fast.png") > 50);
    }
}

TEST_CASE("--noise: a rig file without [noise] gets the frames' own estimate - --noise-out writes the curve used") {
    TempDir d;
    // A camera at analog gain 4 on a dark scene: the default sensor's curve (gain 1) is half its noise.
    auto r = run_tool("sim render --scene dark --size 320x240 --low-light 4 --out " + d.path.string());
    REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    const std::string rig_text = read_file_text(d / "rig.toml");
    const auto at = rig_text.find("[noise]");
    REQUIRE(at != std::string::npos);
    write_text(d / "bare.toml", rig_text.substr(0, at)); // the LEDs only, as a user writes a rig file
    const std::string common = " --method two-shot --m1 " + (d / "m1.png") + " --m2 " + (d / "m2.png");
    auto extract = [&](const std::string& rig, const std::string& noise, const std::string& out) {
        auto x = run_tool("extract --rig " + rig + common + " --out " + (d / (out + ".png")) + noise + " --noise-out " +
                          (d / (out + ".toml")));
        REQUIRE_MESSAGE(x.exit_code == 0, x.output);
        CHECK(x.output.empty());
        return edge_pixels(d / (out + ".png"));
    };
    const int truth = extract(d / "rig.toml", "", "truth");         // the camera's own curve (auto: the rig file's)
    const int est = extract(d / "bare.toml", "", "auto");            // auto without [noise]: estimated
    const int est2 = extract(d / "bare.toml", " --noise estimate", "estimate");
    const int est3 = extract(d / "rig.toml", " --noise estimate", "estimate3"); // estimate even with a [noise]
    const int def = extract(d / "bare.toml", " --noise rig", "default"); // the old fallback: the default sensor's
    CHECK(est == est2);
    CHECK(est == est3);
    CHECK(read_file_text(d / "auto.png") == read_file_text(d / "estimate.png"));
    // The estimate finds about the edges the true curve does (scored against the ground truth: the
    // estimate's curve is lower than the truth's in the darkest codes, so it finds a few more); the default
    // curve, half the noise, finds edges in the noise of the black velvet.
    auto score = [&](const std::string& out) {
        Plane<std::uint8_t> labels, gt, gt_labels;
        REQUIRE(load_gray_image(d / (out + ".png"), labels).empty());
        REQUIRE(load_gray_image(d / "gt_edges.png", gt).empty());
        REQUIRE(load_gray_image(d / "gt_labels.png", gt_labels).empty());
        return score_edges(labels.view(), gt.view(), gt_labels.view(), 8);
    };
    const EdgeScore s_truth = score("truth"), s_est = score("auto"), s_def = score("default");
    CAPTURE(truth);
    CAPTURE(est);
    CAPTURE(def);
    CAPTURE(s_truth.f1);
    CAPTURE(s_est.f1);
    CAPTURE(s_def.precision);
    CHECK(truth >= 100);
    CHECK(s_truth.precision > 0.9);
    CHECK(s_est.precision > 0.9);
    CHECK(std::abs(s_est.f1 - s_truth.f1) <= 0.06);
    CHECK(def > 3 * truth);
    CHECK(s_def.precision < 0.5);
    // --noise-out: a [noise] table a rig file takes, with the gain-4 noise (over 2 codes everywhere).
    for (const char* name : {"auto", "truth", "default"}) {
        CAPTURE(name);
        write_text(d / "with.toml", rig_text.substr(0, at) + read_file_text(d / (std::string(name) + ".toml")));
        RigFile rf;
        REQUIRE(load_rig_file(d / "with.toml", rf).empty());
        REQUIRE(!rf.noise.empty());
        const double s128 = rf.noise.sigma_at(1, 128.0f);
        if (std::string(name) == "default") CHECK(s128 < 1.5);
        else CHECK(s128 > 2.2);
    }
}

TEST_CASE("--ccm: the camera's colour matrix taken out before the extractor - bad matrices are one line, exit 2") {
    TempDir d;
    // A camera that keeps its ISP's colour matrix: the print's saturated colours carry each other's noise.
    auto r = run_tool("sim render --scene print --size 320x240 --isp imx296 --out " + d.path.string());
    REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    const std::string tuning = "2.046,-0.748,-0.298,-0.363,1.990,-0.627,-0.093,-0.465,1.559";
    const std::string common = "extract --rig " + (d / "rig.toml") + " --method two-shot --noise estimate --m1 " +
                               (d / "m1.png") + " --m2 " + (d / "m2.png");
    auto f1 = [&](const std::string& extra, const std::string& out) {
        auto x = run_tool(common + " --out " + (d / out) + extra);
        REQUIRE_MESSAGE(x.exit_code == 0, x.output);
        Plane<std::uint8_t> labels, gt, gt_labels;
        REQUIRE(load_gray_image(d / out, labels).empty());
        REQUIRE(load_gray_image(d / "gt_edges.png", gt).empty());
        REQUIRE(load_gray_image(d / "gt_labels.png", gt_labels).empty());
        return score_edges(labels.view(), gt.view(), gt_labels.view(), 8);
    };
    const EdgeScore kept = f1("", "kept.png");
    const EdgeScore taken = f1(" --ccm " + tuning, "taken.png");
    const EdgeScore srgb = f1(" --ccm " + tuning + " --tone srgb", "srgb.png");
    CAPTURE(kept.f1);
    CAPTURE(kept.precision);
    CAPTURE(taken.f1);
    CHECK(taken.f1 > 0.7);
    CHECK(taken.f1 > kept.f1 + 0.2);
    CHECK(taken.precision > kept.precision);
    CHECK(srgb.f1 == taken.f1); // sRGB is the default tone curve
    CHECK(read_file_text(d / "srgb.png") == read_file_text(d / "taken.png"));
    // The identity changes nothing.
    f1(" --ccm 1,0,0,0,1,0,0,0,1", "identity.png");
    f1("", "plain.png");
    CHECK(read_file_text(d / "identity.png") == read_file_text(d / "plain.png"));
    const std::string out = " --out " + (d / "x.png");
    const BadCase cases[] = {
        {common.substr(8) + out + " --ccm 1,0,0,0,1,0,0,0", "--ccm: colour matrix: 8 numbers (expected nine"},
        {common.substr(8) + out + " --ccm 1,0,0,0,one,0,0,0,1", "--ccm: colour matrix: entry 5 'one' is not a number"},
        {common.substr(8) + out + " --ccm 1,1,0,1,1,0,0,0,1", "--ccm: colour matrix is singular (determinant 0)"},
        {common.substr(8) + out + " --ccm 1,0,0,0,12,0,0,0,1", "--ccm: colour matrix entry 2,2 is 12 (expected -8..8)"},
        {common.substr(8) + out + " --ccm " + tuning + " --tone log", "--tone: unknown tone curve 'log' (srgb, gamma or linear)"},
        {common.substr(8) + out + " --tone gamma", "--tone is used only with --ccm"},
    };
    check_one_line_errors(cases);
}

TEST_CASE("--noise: bad values and frames without usable pixels are one line, exit code 2") {
    TempDir d;
    write_scene(d, Rig::regular(8));
    ColorImage white(160, 120);
    for (int y = 0; y < 120; ++y)
        for (int x = 0; x < 160; ++x) std::fill(white.at(x, y), white.at(x, y) + 3, std::uint8_t{255});
    REQUIRE(save_color_png(d / "white.png", white).empty());
    const std::string m1 = d / "m1.png", m2 = d / "m2.png", out = d / "l.png";
    const BadCase cases[] = {
        {"--rig " + kRig8 + " --method two-shot --m1 " + m1 + " --m2 " + m2 + " --out " + out + " --noise bogus",
         "--noise: unknown source 'bogus'"},
        {"--rig " + kRig8 + " --method single-shot --m1 " + m1 + " --out " + out + " --noise estimate",
         "--noise is not used by --method single-shot"},
        {"--method canny --m1 " + m1 + " --out " + out + " --noise-out " + (d / "n.toml"),
         "--noise-out is not used by --method canny"},
        {"--rig " + kRig8 + " --method two-shot --m1 " + (d / "white.png") + " --m2 " + (d / "white.png") + " --out " +
             out + " --noise estimate",
         "too few unclipped, unshadowed pixels"},
        {"--rig " + kRig8 + " --method two-shot --m1 " + m1 + " --m2 " + m2 + " --out " + out +
             " --noise-out /nonexistent/dir/n.toml",
         "/nonexistent/dir/n.toml: cannot write"},
    };
    check_one_line_errors(cases);
    // auto on frames it cannot estimate from: one warning line, the default sensor's curve, and a result.
    const ToolResult r = run_tool("extract --rig " + kRig8 + " --method two-shot --m1 " + (d / "white.png") + " --m2 " +
                                  (d / "white.png") + " --out " + out);
    CHECK(r.exit_code == 0);
    CHECK(r.output.find("the default sensor's noise curve instead") != std::string::npos);
    CHECK(r.output.find('\n') == r.output.size() - 1);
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
    const BadCase cases[] = {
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
    check_one_line_errors(cases);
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

namespace {

std::uint32_t crc32(const std::string& bytes) {
    std::uint32_t c = 0xFFFFFFFFu;
    for (unsigned char b : bytes) {
        c ^= b;
        for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

std::string be32(std::uint32_t v) {
    return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8), static_cast<char>(v)};
}

std::string png_chunk(const std::string& type, const std::string& data) {
    return be32(static_cast<std::uint32_t>(data.size())) + type + data + be32(crc32(type + data));
}

/// A PNG of a few dozen bytes whose IHDR claims `w` x `h` (8-bit RGB) and
/// whose IDAT holds one byte (a stored zlib block): a reader that trusts
/// the header allocates w * h * 3 bytes before finding the data short.
std::string png_claiming(std::uint32_t w, std::uint32_t h) {
    const std::string ihdr = be32(w) + be32(h) + std::string("\x08\x02\x00\x00\x00", 5);
    const std::string zlib = std::string("\x78\x01\x01\x01\x00\xfe\xff\x00", 8) + be32(0x00010001u); // one 0 byte, adler32
    return std::string("\x89PNG\r\n\x1a\n", 8) + png_chunk("IHDR", ihdr) + png_chunk("IDAT", zlib) + png_chunk("IEND", "");
}

const std::string kOverLimit = "is over the limit (8192 on a side, 16777216 pixels)";

} // namespace

TEST_CASE("an image whose header claims more than the limit is refused before any pixel is allocated") {
    TempDir d;
    // The case: a 16384x16384 PNG cost 3.9 GB in rfcam extract (805 MB per copy).
    const std::string big = d / "big.png";
    write_text(big, png_claiming(16384, 16384));
    ColorImage c;
    Plane<std::uint8_t> g;
    CHECK(load_color_image(big, c) == big + ": image size 16384x16384 " + kOverLimit);
    CHECK(load_gray_image(big, g) == big + ": image size 16384x16384 " + kOverLimit);
    CHECK(c.width == 0);
    // Each side within 8192 but more pixels than the camera's largest frame; one side too long.
    write_text(d / "square.png", png_claiming(8192, 8192));
    CHECK(load_color_image(d / "square.png", c) == (d / "square.png") + ": image size 8192x8192 " + kOverLimit);
    write_text(d / "long.png", png_claiming(8193, 16));
    CHECK(load_color_image(d / "long.png", c) == (d / "long.png") + ": image size 8193x16 " + kOverLimit);
    // At the limit the header passes and the short data is what is refused.
    write_text(d / "max.png", png_claiming(4096, 4096));
    CHECK(load_color_image(d / "max.png", c).find((d / "max.png") + ": corrupt or truncated PNG") == 0);
    // A chunk that claims more bytes than the file has (a fuzzer's 50 bytes: IHDR 8192x8192, then a tEXt of
    // 1.6 GB, which libpng would allocate before finding the data missing) is refused before libpng sees it.
    {
        static const unsigned char kLongText[] = {
            0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48, 0x44, 0x52, 0x00,
            0x00, 0x20, 0x00, 0x00, 0x00, 0x20, 0x00, 0x08, 0x00, 0x00, 0x00, 0x00, 0x57, 0xc1, 0x95, 0x85, 0x62,
            0x4b, 0x47, 0x44, 0x74, 0x45, 0x58, 0x74, 0x00, 0x1f, 0x49, 0x44, 0x41, 0x54, 0x42, 0x60, 0x82};
        const std::span<const unsigned char> text(kLongText, sizeof kLongText);
        const std::string want = "corrupt or truncated PNG (chunk tEXt at byte 33 declares 1649100612 bytes; the file has 9 after its header)";
        CHECK(decode_color_image(text, "t.png", c) == "t.png: " + want);
        CHECK(decode_png_rgb(text, c) == want);
        CHECK(quiet_imdecode(text, 1).empty());
        CHECK(image_size_problem(text) == want);
    }
    // The same limit for the EDGE_FRAME PNG sections (quiet_imdecode) and in memory.
    const std::string bytes = png_claiming(16384, 16384);
    const std::span<const unsigned char> span(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size());
    CHECK(quiet_imdecode(span, 1).empty());
    CHECK(decode_color_image(span, "mem.png", c) == "mem.png: image size 16384x16384 " + kOverLimit);
    std::int64_t w = 0, h = 0;
    CHECK(image_header_size(span, w, h));
    CHECK((w == 16384 && h == 16384));
}

TEST_CASE("the 16384x16384 PNG header is refused within a 256 MiB address-space budget") {
#if defined(__SANITIZE_ADDRESS__)
    // ASan reserves terabytes of shadow memory: an address-space limit cannot be set under it.
    MESSAGE("skipped under AddressSanitizer");
#else
    TempDir d;
    const std::string big = d / "big.png";
    write_text(big, png_claiming(16384, 16384));
    const pid_t pid = fork();
    REQUIRE(pid >= 0);
    if (pid == 0) {
        // The child: what it has mapped now, plus 256 MiB. The 805 MB pixel buffer the
        // reader allocated before the limit fails here (cv::Mat throws, uncaught: abort).
        long pages = 0;
        if (FILE* f = std::fopen("/proc/self/statm", "r")) {
            if (std::fscanf(f, "%ld", &pages) != 1) pages = 0;
            std::fclose(f);
        }
        const rlim_t budget = static_cast<rlim_t>(pages) * static_cast<rlim_t>(sysconf(_SC_PAGESIZE)) + (rlim_t{256} << 20);
        const rlimit lim{budget, budget};
        if (pages == 0 || setrlimit(RLIMIT_AS, &lim) != 0) _exit(3);
        ColorImage c;
        const auto t0 = std::chrono::steady_clock::now();
        const std::string e = load_color_image(big, c);
        const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        _exit(e == big + ": image size 16384x16384 " + kOverLimit && s < 0.5 ? 0 : 4);
    }
    int status = 0;
    REQUIRE(waitpid(pid, &status, 0) == pid);
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
#endif
}

TEST_CASE("rfcam extract: an image over the limit (PNG, BMP, JPEG header) or an oversized file is one line, exit 2") {
    TempDir d;
    write_scene(d, Rig::regular(8));
    write_text(d / "big.png", png_claiming(16384, 16384));
    // BMP: BITMAPINFOHEADER 20000 x -20000 (top-down); JPEG: SOF0 of 65535 x 65535.
    std::string bmp = "BM";
    auto le32 = [&](std::uint32_t v) {
        for (int i = 0; i < 4; ++i) bmp += static_cast<char>((v >> (8 * i)) & 0xFF);
    };
    le32(54), le32(0), le32(54), le32(40), le32(20000), le32(static_cast<std::uint32_t>(-20000)), le32(0x00180001u);
    bmp += std::string(24, '\0');
    write_text(d / "big.bmp", bmp);
    const std::string jpeg = std::string("\xff\xd8\xff\xc0\x00\x11\x08\xff\xff\xff\xff\x03\x01\x22\x00\x02\x11\x01\x03\x11\x01"
                                         "\xff\xd9", 23);
    write_text(d / "big.jpg", jpeg);
    // A file over 64 MiB (sparse): refused after reading at most the limit and one byte more.
    {
        write_text(d / "huge.png", png_claiming(16, 16));
        REQUIRE(truncate((d / "huge.png").c_str(), static_cast<off_t>(kMaxImageFileBytes) + 1) == 0);
    }
    struct Case {
        std::string file, expect;
    } cases[] = {
        {"big.png", "image size 16384x16384 " + kOverLimit},
        {"big.bmp", "image size 20000x20000 " + kOverLimit},
        {"big.jpg", "image size 65535x65535 " + kOverLimit},
        {"huge.png", "more than 67108864 bytes, the most an image file may have"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.file);
        const ToolResult r = run_tool("extract --rig " + kRig8 + " --method two-shot --m1 " + (d / c.file) + " --m2 " +
                                      (d / "m2.png") + " --out " + (d / "l.png"));
        CHECK(r.exit_code == 2);
        CHECK(r.output == "rfcam extract: " + (d / c.file) + ": " + c.expect + "\n");
    }
}

TEST_CASE("without OpenCV's decoder (rfcamd) a JPEG or BMP is one line - PNG round trips through libpng") {
    REQUIRE(static_cast<bool>(other_image_decoder())); // the tests link image_io_cv, as the rfcam tool does
    const OtherImageDecoder saved = other_image_decoder();
    set_other_image_decoder(nullptr);
    // A BMP header of 4x4 at 24 bits (pixels cut off: never reached).
    std::string bmp = "BM" + std::string(12, '\0');
    const std::uint32_t fields[] = {40, 4, 4};
    for (std::uint32_t v : fields)
        for (int i = 0; i < 4; ++i) bmp += static_cast<char>((v >> (8 * i)) & 0xFF);
    bmp += std::string(24, '\0');
    const std::span<const unsigned char> bytes(reinterpret_cast<const unsigned char*>(bmp.data()), bmp.size());
    ColorImage img;
    const std::string err = decode_color_image(bytes, "frame.bmp", img);
    set_other_image_decoder(saved);
    CHECK(err == "frame.bmp: a JPEG or BMP image; this program reads PNG only (convert it, e.g. with `rfcam`'s tools)");

    // libpng's writer (what rfcamd sends and save_color_png writes) and reader, any size.
    ColorImage c(5, 2);
    for (std::size_t i = 0; i < c.pixels.size(); ++i) c.pixels[i] = static_cast<std::uint8_t>(i * 37);
    std::vector<std::uint8_t> png;
    REQUIRE(encode_png_rgb(c, png, true).empty());
    ColorImage back;
    REQUIRE(decode_png_rgb(png, back).empty());
    CHECK(back.width == 5);
    CHECK(back.height == 2);
    CHECK(back.pixels == c.pixels);
    Plane<std::uint8_t> g(3, 1);
    g.at(0, 0) = 0, g.at(1, 0) = 128, g.at(2, 0) = 255;
    REQUIRE(encode_png_gray(g.view(), png).empty());
    Plane<std::uint8_t> gb;
    REQUIRE(decode_png_gray(png, gb).empty());
    CHECK(gb.width() == 3);
    CHECK(gb.at(1, 0) == 128);
    CHECK(gb.at(2, 0) == 255);
    CHECK(decode_png_gray(std::span<const unsigned char>(png.data(), 20), gb) != "");
}
