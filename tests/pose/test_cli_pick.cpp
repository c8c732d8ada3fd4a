// SPDX-License-Identifier: MIT
// `rfcam pick` end to end on a rendered bin, and every bad-input path (one line, exit 2).
#include "appliance/run_tool.hpp"

#include <algorithm>
#include <cmath>
#include <doctest/doctest.h>
#include <fstream>
#include <nlohmann/json.hpp>

using namespace rfcam::test;

namespace {

int lines(const std::string& s) {
    int n = 0;
    for (char c : s) n += c == '\n';
    return n;
}

std::string pick_args(const TempDir& d, const std::string& model, const std::string& m1, const std::string& m2) {
    return "pick --rig " + (d / "s/rig.toml") + " --model " + model + " --m1 " + m1 + " --m2 " + m2 + " --out " + (d / "poses.json");
}

} // namespace

TEST_CASE("rfcam pick writes poses.json and the picture from a rendered bin, bad input is one line and exit 2") {
    // One rendered bin for every subcase (doctest runs the body once per subcase).
    static TempDir d;
    static const int rendered = run_tool("sim render --scene bin --seed 5 --size 512x384 --out " + (d / "s")).exit_code;
    REQUIRE(rendered == 0);
    const std::string m1 = d / "s/m1.png", m2 = d / "s/m2.png";

    SUBCASE("detections are written with their poses and drawn over M1") {
        const ToolResult p = run_tool(pick_args(d, "flange-shaft", m1, m2) + " --vis " + (d / "vis.png"));
        CHECK(p.exit_code == 0);
        std::ifstream f(d / "poses.json");
        const auto j = nlohmann::json::parse(f);
        CHECK(j["width"] == 512);
        REQUIRE(j["detections"].is_array());
        CHECK(j["detections"].size() >= 2);
        for (const auto& det : j["detections"]) {
            CHECK(det["model"] == "flange-shaft");
            // Parts lie in the bin, 420-530 mm from the camera. Weak detections (score under 0.5; without
            // --floor-depth-mm nothing refuses a pose under the floor) are the matcher's to judge:
            // tests/pose/test_matcher.cpp and `rfcam eval --picking`.
            if (det["score"].get<double>() >= 0.5) {
                CHECK(det["z_mm"].get<double>() > 420.0);
                CHECK(det["z_mm"].get<double>() < 530.0);
            }
            CHECK(det["rotation"].size() == 3);
            CHECK(det["coverage"].get<double>() >= 0.7);
        }
        CHECK(std::filesystem::file_size(d / "vis.png") > 1000);
    }
    SUBCASE("--floor-depth-mm: no pose reaches beyond the floor") {
        // A floor at 470 mm, above most of the bin: what is returned lies in front of it.
        const ToolResult p = run_tool(pick_args(d, "flange-shaft", m1, m2) + " --floor-depth-mm 470");
        CHECK(p.exit_code == 0);
        std::ifstream f(d / "poses.json");
        const auto j = nlohmann::json::parse(f);
        for (const auto& det : j["detections"]) CHECK(det["z_mm"].get<double>() < 475.0); // the origin is above the part's lowest point
        for (const char* bad : {"10", "-5", "20000"}) {
            const ToolResult b = run_tool(pick_args(d, "flange-shaft", m1, m2) + " --floor-depth-mm " + bad);
            CHECK(b.exit_code == 2);
            CHECK(lines(b.output) == 1);
            CHECK(b.output.find("--floor-depth-mm") != std::string::npos);
        }
    }
    SUBCASE("--no-shading: the lowest outline cost always, still a valid result") {
        const ToolResult p = run_tool(pick_args(d, "flange-shaft", m1, m2) + " --no-shading");
        CHECK(p.exit_code == 0);
        std::ifstream f(d / "poses.json");
        const auto j = nlohmann::json::parse(f);
        CHECK(j["detections"].size() >= 2);
        for (const auto& det : j["detections"]) CHECK(det["coverage"].get<double>() >= 0.7);
    }
    SUBCASE("an empty edge map (M1 twice) gives an empty result") {
        const ToolResult p = run_tool(pick_args(d, "t-bar", m1, m1));
        CHECK(p.exit_code == 0);
        std::ifstream f(d / "poses.json");
        CHECK(nlohmann::json::parse(f)["detections"].empty());
    }
    SUBCASE("unknown model") {
        const ToolResult p = run_tool(pick_args(d, "sprocket", m1, m2));
        CHECK(p.exit_code == 2);
        CHECK(lines(p.output) == 1);
        CHECK(p.output.find("unknown model 'sprocket'") != std::string::npos);
    }
    SUBCASE("malformed model files") {
        for (const std::string& text : {std::string("name = \"x\"\n[[box]]\ncenter = [0, 0]\nhalf = [1, 1, 1]\n"),
                                        std::string("name = \"x\"\n[[cylinder]]\ncenter = [0, 0, 0]\nradius = -3\nhalf_length = 5\n"),
                                        std::string("name = \"x\"\ncolour = 3\n"), std::string("name = \"x\"\n"),
                                        std::string("this is [not toml"),
                                        std::string("name = \"x\"\nsymmetry_z = 1e300\n[[box]]\ncenter = [0, 0, 0]\nhalf = [1, 1, 1]\n"),
                                        std::string("name = \"x\"\ntilt_a_deg = \"abc\"\n[[box]]\ncenter = [0, 0, 0]\nhalf = [1, 1, 1]\n"),
                                        std::string("name = \"x\"\n[[cylinder]]\ncenter = [0, 0, 0]\nradius = \"5\"\nhalf_length = 5\n"),
                                        std::string("name = \"a b\"\n[[box]]\ncenter = [0, 0, 0]\nhalf = [1, 1, 1]\n"),
                                        std::string("name = \"x\"\n\xc8\x9e = 1\n"),
                                        std::string("# a model file over 1 MiB\n") + std::string(std::size_t{1} << 20, ' ')}) {
            CAPTURE(text);
            write_text(d / "m.toml", text);
            const ToolResult p = run_tool(pick_args(d, d / "m.toml", m1, m2));
            CHECK(p.exit_code == 2);
            CHECK(lines(p.output) == 1);
            CHECK(p.output.find((d / "m.toml") + ": ") != std::string::npos); // the error names the file
            CHECK(std::all_of(p.output.begin(), p.output.end(),
                              [](unsigned char c) { return c == '\n' || (c >= 0x20 && c < 0x7f); }));
        }
        const ToolResult p = run_tool(pick_args(d, d / "missing.toml", m1, m2));
        CHECK(p.exit_code == 2);
        CHECK(lines(p.output) == 1);
    }
    SUBCASE("a model file that is good is matched") {
        write_text(d / "plate.toml", "name = \"plate\"\nrest_rpy_deg = [0, 0, 0]\ntilt_a_deg = 10\ntilt_b_deg = 10\n"
                                     "symmetry_z = 2\n[[box]]\ncenter = [0, 0, 0]\nhalf = [30, 15, 4]\n");
        const ToolResult p = run_tool(pick_args(d, d / "plate.toml", m1, m2));
        CHECK(p.exit_code == 0);
        CHECK(lines(p.output) == 1);
    }
    SUBCASE("unreadable images and mismatched sizes") {
        write_text(d / "junk.png", "not a png");
        for (const std::string& img : {d / "nothere.png", d / "junk.png"}) {
            const ToolResult p = run_tool(pick_args(d, "flange-shaft", img, m2));
            CHECK(p.exit_code == 2);
            CHECK(lines(p.output) == 1);
        }
        REQUIRE(run_tool("sim render --scene bin --size 160x120 --out " + (d / "small")).exit_code == 0);
        const ToolResult p = run_tool(pick_args(d, "flange-shaft", m1, d / "small/m2.png"));
        CHECK(p.exit_code == 2);
        CHECK(lines(p.output) == 1);
    }
    SUBCASE("--help names the model option") {
        const ToolResult p = run_tool("pick --help");
        CHECK(p.exit_code == 0);
        CHECK(p.output.find("--model") != std::string::npos);
    }
}

TEST_CASE("rfcam eval --picking on a small bin writes its table") {
    TempDir d;
    // 320x240 keeps it quick; the quality is measured at 1024x768 (docs/picking.md).
    const ToolResult r = run_tool("eval --picking --seeds 1 --size 320x240 --out " + (d / "e"));
    REQUIRE(r.exit_code == 0);
    std::ifstream f(d / "e/picking.json");
    const auto j = nlohmann::json::parse(f);
    REQUIRE(j["rows"].size() == 4);
    for (const auto& row : j["rows"]) {
        CHECK(row["images"] == 1);
        CHECK(row["topmost"].get<int>() >= 1);
        CHECK(row["detection_rate"].get<double>() >= 0.0);
        CHECK(row["detection_rate"].get<double>() <= 1.0);
    }
    CHECK(j["rows"][0]["edges"] == "two-shot");
    CHECK(j["rows"][0]["matching"] == "directed");
    CHECK(j["rows"][3]["edges"] == "canny");
    CHECK(std::filesystem::exists(d / "e/picking.md"));
    CHECK(std::filesystem::exists(d / "e/picking-bin-s1.png"));
    // Every detection is listed with its verdict; the verdicts add up to the row's count.
    int wrong = 0;
    for (const auto& det : j["detections"]) {
        CHECK(det["seed"] == 1);
        CHECK(det["score"].get<double>() >= 0.4);
        CHECK(det["coverage"].get<double>() >= 0.7);
        CHECK(det["cost_px"].get<double>() <= 2.0);
        if (det["edges"] == "two-shot" && det["matching"] == "directed") wrong += !det["correct"].get<bool>();
        if (det["correct"].get<bool>()) {
            CHECK(det["nearest_t_err_mm"].get<double>() <= 10.0);
            CHECK(det["nearest_r_err_deg"].get<double>() <= 10.0);
            CHECK(det["nearest_truth_cost_px"].get<double>() >= 0.0);
        }
        // The depth part of the translation error is no larger than all of it.
        if (det["nearest_t_err_mm"].get<double>() >= 0.0)
            CHECK(std::abs(det["nearest_dz_mm"].get<double>()) <= det["nearest_t_err_mm"].get<double>() + 1e-9);
    }
    CHECK(wrong == std::lround(j["rows"][0]["false_per_image"].get<double>()));
    // One row only; an unknown row name is bad input.
    // With a higher --min-score every detection listed scores at least that.
    const ToolResult one = run_tool("eval --picking --seeds 1 --first-seed 2 --size 320x240 --variants canny/plain --min-score 0.6 --out " + (d / "c"));
    REQUIRE(one.exit_code == 0);
    std::ifstream fc(d / "c/picking.json");
    const auto jc = nlohmann::json::parse(fc);
    REQUIRE(jc["rows"].size() == 1);
    CHECK(jc["rows"][0]["edges"] == "canny");
    CHECK(std::filesystem::exists(d / "c/picking-bin-s2.png"));
    CHECK(!jc["detections"].empty());
    for (const auto& det : jc["detections"]) CHECK(det["score"].get<double>() >= 0.6);
    const ToolResult over = run_tool("eval --picking --seeds 1 --size 320x240 --min-score 1.5 --out " + (d / "c"));
    CHECK(over.exit_code == 2);
    CHECK(over.output.find("--min-score") != std::string::npos);
    const ToolResult bad = run_tool("eval --picking --seeds 1 --size 320x240 --variants two-shot/fancy --out " + (d / "c"));
    CHECK(bad.exit_code == 2);
    CHECK(bad.output.find("unknown variant 'two-shot/fancy'") != std::string::npos);
    CHECK(run_tool("eval --picking --seeds 0 --out " + (d / "e")).exit_code == 2);
    CHECK(run_tool("eval --picking --size 12 --out " + (d / "e")).exit_code == 2);
}
