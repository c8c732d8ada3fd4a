// SPDX-License-Identifier: MIT
// The evaluation harness on the quick suite: every method scored, reports and montages written.
#include "eval.hpp"
#include "run_tool.hpp"

#include <doctest/doctest.h>
#include <filesystem>
#include <fstream>
#include <sstream>

using namespace rfcam;

TEST_CASE("eval scores every method on the quick suite") {
    test::TempDir d;
    std::vector<sim::SimConfig> suite;
    REQUIRE(eval::make_suite("quick", suite).empty());
    std::vector<eval::MethodSpec> methods;
    REQUIRE(eval::parse_methods("all", methods).empty());
    eval::Report report;
    int progress_lines = 0;
    REQUIRE(eval::run(suite, methods, d.path.string(), report, [&](const std::string&) { ++progress_lines; }).empty());
    CHECK(progress_lines == static_cast<int>(suite.size()));
    REQUIRE(report.scenes.size() == suite.size());
    for (const auto& s : report.scenes) {
        CAPTURE(s.scene);
        CHECK(std::filesystem::file_size(d.path / (s.scene + ".png")) > 1000);
        for (const auto& r : s.results) {
            CAPTURE(r.method);
            // Feris needs the RGB rig; everything else runs everywhere.
            CHECK(r.ran == (r.method != "feris" || s.leds == 3));
            if (!r.ran) continue;
            CHECK(r.score.f1 >= 0.0);
            CHECK(r.score.f1 <= 1.0);
            // Printed color textures hide shadow hues from two-shot (the
            // paper's stated limitation); plain scenes must score well.
            if (r.method == "two-shot" && (s.scene == "shapes" || s.scene == "bin")) CHECK(r.score.f1 > 0.75);
            if (r.method == "conventional") CHECK(r.score.recall > 0.8);
            // Every true pixel is in one shadow-width class, every match too.
            CHECK(r.score.truth_by_width[0] + r.score.truth_by_width[1] + r.score.truth_by_width[2] == r.score.truth);
            CHECK(r.score.matched_by_width[0] + r.score.matched_by_width[1] + r.score.matched_by_width[2] == r.score.matched);
        }
    }
    const std::string md = eval::to_markdown(report), json = eval::to_json(report);
    CHECK(md.find("| **mean** |") != std::string::npos);
    CHECK(json.find("\"f1\":") != std::string::npos);
    CHECK(json.find("\"two-shot-hexagon\"") != std::string::npos);
    CHECK(json.find("\"recall_by_shadow_width\": {") != std::string::npos);
    CHECK(md.find("## Recall by shadow width") != std::string::npos);
}

TEST_CASE("eval runs two-shot on the fast path, the reference's scores exactly - --reference runs the reference") {
    // One scene of the quick suite: the pipeline's tests compare the two implementations scene by scene;
    // this checks what eval runs and reports.
    std::vector<sim::SimConfig> suite;
    REQUIRE(eval::make_suite("quick", suite).empty());
    suite.resize(1);
    std::vector<eval::MethodSpec> methods;
    REQUIRE(eval::parse_methods("two-shot,two-shot-paper,conventional,canny", methods).empty());
    eval::Report fast, reference;
    test::TempDir d;
    REQUIRE(eval::run(suite, methods, (d / "fast"), fast, {}).empty());
    REQUIRE(eval::run(suite, methods, (d / "reference"), reference, {}, true, Implementation::Reference).empty());
    REQUIRE(fast.scenes.size() == reference.scenes.size());
    int fast_runs = 0;
    for (std::size_t i = 0; i < fast.scenes.size(); ++i) {
        const auto& f = fast.scenes[i].results;
        const auto& r = reference.scenes[i].results;
        REQUIRE(f.size() == r.size());
        for (std::size_t k = 0; k < f.size(); ++k) {
            CAPTURE(fast.scenes[i].scene);
            CAPTURE(f[k].method);
            if (!f[k].ran) continue;
            // The noise-aware two-shot always has a fast path; the paper's on the HSV plane, conventional and Canny do not.
            if (f[k].method == "two-shot") {
                CHECK(f[k].implementation.rfind("fast-", 0) == 0);
                ++fast_runs;
            } else {
                CHECK(f[k].implementation == (f[k].method == "canny" ? "opencv" : "reference"));
            }
            CHECK(r[k].implementation == (r[k].method == "canny" ? "opencv" : "reference"));
            CHECK(f[k].score.detected == r[k].score.detected);
            CHECK(f[k].score.matched == r[k].score.matched);
            CHECK(f[k].score.labelled == r[k].score.labelled);
            CHECK(f[k].score.f1 == r[k].score.f1);
            CHECK(f[k].score.orientation_accuracy == r[k].score.orientation_accuracy);
        }
    }
    CHECK(fast_runs == static_cast<int>(suite.size()));
    const std::string md = eval::to_markdown(fast), json = eval::to_json(fast);
    CHECK(md.find("Extractors: two-shot fast-") != std::string::npos);
    CHECK(md.find("conventional reference") != std::string::npos);
    CHECK(json.find("\"implementation\": \"fast-") != std::string::npos);
    CHECK(eval::to_json(reference).find("\"implementation\": \"fast-") == std::string::npos);
}

TEST_CASE("rfcam eval: reports on disk, bad arguments exit 2") {
    test::TempDir d;
    auto r = test::run_tool("eval --suite quick --methods two-shot,canny --out " + (d / "out"));
    REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    CHECK(r.output.find("[4/4]") != std::string::npos);
    CHECK(std::filesystem::exists(d / "out/report.md"));
    CHECK(std::filesystem::exists(d / "out/report.json"));
    r = test::run_tool("eval --suite huge --out " + (d / "x"));
    CHECK(r.exit_code == 2);
    CHECK(r.output.find("unknown suite 'huge'") != std::string::npos);
    r = test::run_tool("eval --methods two-shot,magic --out " + (d / "x"));
    CHECK(r.exit_code == 2);
    CHECK(r.output.find("unknown method 'magic'") != std::string::npos);
    r = test::run_tool("eval --suite quick --out /proc/rfcam-not-here");
    CHECK(r.exit_code == 2);
    r = test::run_tool("eval --suite quick --low-light 0.5 --out " + (d / "x"));
    CHECK(r.exit_code == 2);
    CHECK(r.output.find("--low-light") != std::string::npos);
}

TEST_CASE("rfcam eval --low-light: the noise curve from the camera, the pair's own estimate, the default sensor's") {
    test::TempDir d;
    std::vector<eval::MethodSpec> all;
    REQUIRE(eval::parse_methods("all", all).empty());
    for (const auto& m : all) CHECK(m.name != "two-shot-default-noise"); // named only
    auto r = test::run_tool("eval --suite quick --low-light 4 --methods two-shot,two-shot-estimated,two-shot-default-noise "
                            "--out " + (d / "out"));
    REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    CHECK(r.output.find("shapes-g4:") != std::string::npos); // every scene at gain 4
    std::ifstream f(d / "out/report.json");
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string json = ss.str();
    for (const char* m : {"\"two-shot\"", "\"two-shot-estimated\"", "\"two-shot-default-noise\""})
        CHECK(json.find(m) != std::string::npos);
    CHECK(json.find("\"bin-g4\"") != std::string::npos);
}

TEST_CASE("rfcam eval --isp: the camera each scene went through, in report.json and report.md") {
    test::TempDir d;
    auto r = test::run_tool("eval --suite quick --methods two-shot --isp imx296-identity --pairs 2 --out " + (d / "out"));
    REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    auto read = [](const std::filesystem::path& p) {
        std::ifstream f(p);
        std::stringstream ss;
        ss << f.rdbuf();
        return ss.str();
    };
    const std::string json = read(d / "out/report.json"), md = read(d / "out/report.md");
    CHECK(json.find("\"white_balance\": [\n          3.39,\n          1.0,\n          1.63\n        ]") != std::string::npos);
    CHECK(json.find("\"pairs\": 2") != std::string::npos);
    CHECK(json.find("\"demosaic\": false") != std::string::npos);
    CHECK(md.find("Camera: colour filters that overlap (report.json: sensor.colour_response); the ISP's white-balance "
                  "gains [3.39, 1.00, 1.63]; the identity colour matrix; M1 and M2 each the mean of 2 frames.") !=
          std::string::npos);
    CHECK(json.find("\"unmixed\": false") != std::string::npos);
    // The tuned camera's matrix: taken out of the frames unless --keep-ccm.
    r = test::run_tool("eval --suite quick --methods two-shot --isp imx296 --out " + (d / "tuned"));
    REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    CHECK(read(d / "tuned/report.json").find("\"unmixed\": true") != std::string::npos);
    CHECK(read(d / "tuned/report.md").find("; a colour matrix (report.json: sensor.ccm), taken out of the frames before the "
                                           "methods.") != std::string::npos);
    r = test::run_tool("eval --suite quick --methods two-shot --isp imx296 --keep-ccm --out " + (d / "kept"));
    REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    CHECK(read(d / "kept/report.json").find("\"unmixed\": false") != std::string::npos);
    CHECK(read(d / "kept/report.md").find("left in the frames.") != std::string::npos);
    // The plain camera: the gains 1, the identity, and no camera line.
    r = test::run_tool("eval --suite quick --methods two-shot --out " + (d / "plain"));
    REQUIRE_MESSAGE(r.exit_code == 0, r.output);
    CHECK(read(d / "plain/report.json").find("\"pairs\": 1") != std::string::npos);
    CHECK(read(d / "plain/report.md").find("Camera:") == std::string::npos);
    r = test::run_tool("eval --suite quick --isp vivid --out " + (d / "x"));
    CHECK(r.exit_code == 2);
    CHECK(r.output.find("--isp: unknown ISP colour mode 'vivid' (none, imx296, imx296-identity or imx296-filters)") != std::string::npos);
}
