// SPDX-License-Identifier: MIT
// `rfcam sim render` on the command line: files written, reproducible, bad input is exit 2.
#include <algorithm>
#include <cstdlib>
#include <doctest/doctest.h>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace {

fs::path temp_dir() {
    static const fs::path d = fs::temp_directory_path() / ("rfcam-rig-test-" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
}

/// Runs the tool with arguments; returns its exit code, stderr in `err`.
int run(const std::string& args, std::string* err = nullptr) {
    const fs::path e = temp_dir() / "stderr.txt";
    const std::string cmd = std::string(RFCAM_TOOL) + " " + args + " >/dev/null 2>" + e.string();
    const int status = std::system(cmd.c_str());
    if (err) {
        std::ifstream in(e);
        err->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

} // namespace

TEST_CASE("sim render writes every file, reproducibly, and re-renders from scene.toml") {
    const fs::path a = temp_dir() / "a", b = temp_dir() / "b", c = temp_dir() / "c";
    REQUIRE(run("sim render --scene bin --seed 7 --size 64x48 --out " + a.string()) == 0);
    for (const char* f : {"m1.png", "m2.png", "flash_0.png", "flash_7.png", "ambient.png", "white.png", "gt_edges.png",
                          "gt_labels.png", "rig.toml", "scene.toml"})
        CHECK_MESSAGE(fs::exists(a / f), f);
    CHECK_FALSE(fs::exists(a / "flash_8.png"));
    REQUIRE(run("sim render --scene bin --seed 7 --size 64x48 --out " + b.string()) == 0);
    CHECK(slurp(a / "m1.png") == slurp(b / "m1.png"));
    REQUIRE(run("sim render --from " + (a / "scene.toml").string() + " --out " + c.string()) == 0);
    CHECK(slurp(a / "m1.png") == slurp(c / "m1.png"));
    CHECK(slurp(a / "gt_labels.png") == slurp(c / "gt_labels.png"));
    // rig.toml is a rig file `rfcam extract` reads.
    REQUIRE(run("extract --rig " + (a / "rig.toml").string() + " --method two-shot --m1 " + (a / "m1.png").string() +
                " --m2 " + (a / "m2.png").string() + " --out " + (a / "L.png").string()) == 0);
    REQUIRE(run("sim render --scene box --size 64x48 --leds 3 --out " + c.string()) == 0);
    CHECK(fs::exists(c / "flash_2.png"));
    CHECK(run("sim list") == 0);
}

TEST_CASE("bad arguments: one-line error, exit 2") {
    const std::string out = " --out " + (temp_dir() / "bad").string();
    struct Case {
        std::string args, mentions;
    };
    // An output folder that cannot exist: below a regular file.
    const fs::path file = temp_dir() / "plainfile";
    std::ofstream(file) << "x";
    for (const Case& c : {Case{"sim render --scene nosuch" + out, "nosuch"},
                          Case{"sim render --scene box --size 0x0" + out, "--size"},
                          Case{"sim render --scene box --size 100000x5" + out, "--size"},
                          Case{"sim render --scene box --size big" + out, "--size"},
                          Case{"sim render --scene box --leds 1" + out, "--leds"},
                          Case{"sim render --scene box --seed -3" + out, "seed"},
                          Case{"sim render --scene box --out " + (file / "sub").string(), "plainfile"},
                          Case{"sim render --from /nonexistent/scene.toml" + out, "/nonexistent/scene.toml"},
                          Case{"sim render" + out, "--scene"}}) {
        CAPTURE(c.args);
        std::string err;
        CHECK(run(c.args, &err) == 2);
        CHECK(err.find(c.mentions) != std::string::npos);
        CHECK(std::count(err.begin(), err.end(), '\n') == 1);
    }
}
