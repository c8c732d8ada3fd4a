// SPDX-License-Identifier: MIT
// Scene checks, normals from depth, the scene catalog and scenes from disparity files.
#include "rfcam/rig/scene.hpp"

#include "image_io.hpp"
#include "procedural.hpp"
#include "read_file.hpp"
#include "sim_math.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace rfcam::sim {

namespace {

constexpr SceneInfo kCatalog[] = {
    {"box", "one box on a table (the simplest case)", false},
    {"boxes", "a few neutral boxes on a table, one on top of another", false},
    {"cylinders", "standing and lying cylinders on a table", false},
    {"spheres", "spheres resting on a table", false},
    {"shapes", "boxes, cylinders and spheres together", false},
    {"checker", "objects in front of a checkerboard wall and on a checkered table", false},
    {"noise", "objects and background in smooth color noise", false},
    {"print", "objects in front of a printed poster of colored shapes (paper Fig. 6-7)", false},
    {"bin", "a bin of randomly piled semi-specular parts seen from above (bin picking)", false},
    {"bin-mixed", "a bin of three kinds of parts (flange shafts, L brackets, Ts) seen from above (bin picking)", false},
    {"thin", "thin rods, wires and a comb in front of a wall", false},
    {"colored", "saturated red, green, blue, yellow objects on a gray table", false},
    {"specular", "semi-specular and glossy objects (paper Fig. 9-10)", false},
    {"dark", "neutral objects, one or two dark, on black velvet (albedo 0.02-0.04) filling most of the view", false},
    {"black", "black paint, plastic and rubber (albedo 0.03-0.10) on a gray table, a black board before the wall", false},
    {"poster", "objects in front of a poster of flat saturated colors covering the wall and part of the table", false},
    {"plastic", "saturated semi-glossy plastic boxes and cylinders piled in a saturated tray, seen from above", false},
    {"card", "a flat white card filling the view (the color calibration target; no edges)", false},
    {"cones", "Middlebury 'cones' (disparity + image from files)", true},
    {"teddy", "Middlebury 'teddy' (disparity + image from files)", true},
};

bool plane_ok(const Plane<float>& p, int w, int h) { return p.width() == w && p.height() == h; }

std::string read_text(const std::string& path, std::string& out) {
    return read_file_at_most(path, kMaxTomlFileBytes, "a scene's info.txt", out);
}

bool has_middlebury(const std::filesystem::path& dir) {
    std::error_code ec;
    return std::filesystem::exists(dir / "cones" / "groundtruth.png", ec);
}

double srgb_to_linear(double v) {
    return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

} // namespace

Camera Camera::for_size(int width, int height) {
    Camera c;
    c.width = width;
    c.height = height;
    // 640x480 gets f = 704 px (a 49 degree horizontal field of view).
    c.focal_px = 1.1 * std::sqrt(double(width) * width + double(height) * height) / 1.25;
    c.cx = (width - 1) / 2.0;
    c.cy = (height - 1) / 2.0;
    return c;
}

std::string Scene::validate() const {
    const int w = camera.width, h = camera.height;
    if (auto e = check_size(w, h); !e.empty()) return "scene '" + name + "': " + e;
    if (!(camera.focal_px > 0.0) || !std::isfinite(camera.focal_px) || !std::isfinite(camera.cx) ||
        !std::isfinite(camera.cy))
        return "scene '" + name + "': camera focal_px must be > 0 and the principal point finite";
    if (!plane_ok(depth_mm, w, h)) return "scene '" + name + "': depth map size differs from the camera";
    for (const auto& a : albedo)
        if (!plane_ok(a, w, h)) return "scene '" + name + "': albedo size differs from the camera";
    const bool normals = normal[0].width() != 0;
    if (normals)
        for (const auto& n : normal)
            if (!plane_ok(n, w, h)) return "scene '" + name + "': normal map size differs from the camera";
    if (has_specular() && (!plane_ok(specular, w, h) || !plane_ok(shininess, w, h)))
        return "scene '" + name + "': specular and shininess maps must both match the camera";
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float z = depth_mm.at(x, y);
            if (!std::isfinite(z) || z <= 0.0f)
                return "scene '" + name + "': depth must be finite and > 0 (pixel " + std::to_string(x) + "," +
                       std::to_string(y) + ")";
            for (const auto& a : albedo)
                if (!std::isfinite(a.at(x, y)) || a.at(x, y) < 0.0f)
                    return "scene '" + name + "': albedo must be finite and >= 0";
        }
    return {};
}

void Scene::ensure_normals(int smoothing_radius_px) {
    if (normal[0].width() != 0) return;
    const int w = camera.width, h = camera.height;
    // Optionally smooth depth (only across similar depths) so quantized
    // depth maps (disparity steps) do not make terraced normals.
    Plane<float> z = depth_mm;
    if (smoothing_radius_px > 0) {
        const int r = smoothing_radius_px;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const float c = depth_mm.at(x, y);
                double sum = 0.0;
                int cnt = 0;
                for (int dy = -r; dy <= r; ++dy)
                    for (int dx = -r; dx <= r; ++dx) {
                        const int qx = std::clamp(x + dx, 0, w - 1), qy = std::clamp(y + dy, 0, h - 1);
                        const float v = depth_mm.at(qx, qy);
                        if (std::abs(v - c) < 0.03f * c) sum += v, ++cnt;
                    }
                z.at(x, y) = static_cast<float>(sum / cnt);
            }
    }
    auto point = [&](int x, int y) {
        const double d = z.at(x, y);
        return Vec3{d * (x - camera.cx) / camera.focal_px, d * (y - camera.cy) / camera.focal_px, d};
    };
    for (auto& n : normal) n.resize(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const Vec3 p = point(x, y);
            auto side = [&](int ax, int ay) {
                // The one-sided difference with the smaller depth step.
                const bool has_f = x + ax < w && y + ay < h, has_b = x - ax >= 0 && y - ay >= 0;
                const Vec3 f = has_f ? point(x + ax, y + ay) - p : Vec3{};
                const Vec3 b = has_b ? p - point(x - ax, y - ay) : Vec3{};
                if (!has_b) return f;
                if (!has_f) return b;
                return std::abs(f.z) <= std::abs(b.z) ? f : b;
            };
            Vec3 c = normalize(cross(side(1, 0), side(0, 1)));
            if (dot(c, p) > 0.0) c = -c;
            if (norm(c) == 0.0) c = {0.0, 0.0, -1.0};
            normal[0].at(x, y) = static_cast<float>(c.x);
            normal[1].at(x, y) = static_cast<float>(c.y);
            normal[2].at(x, y) = static_cast<float>(c.z);
        }
}

std::span<const SceneInfo> scene_catalog() { return kCatalog; }

bool is_scene_name(std::string_view name) {
    return std::any_of(std::begin(kCatalog), std::end(kCatalog), [&](const SceneInfo& s) { return s.name == name; });
}

std::string check_size(int width, int height) {
    if (width < 16 || height < 16 || width > 4096 || height > 4096 ||
        static_cast<long long>(width) * height > 4200000LL)
        return "size " + std::to_string(width) + "x" + std::to_string(height) +
               " is outside 16x16 .. 4096x4096 (at most 4.2 megapixels)";
    return {};
}

std::string found_data_dir() {
    if (const char* env = std::getenv("RFCAM_MIDDLEBURY_DIR"); env && *env) return env;
    std::vector<std::filesystem::path> starts;
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) starts.push_back(exe.parent_path());
    const auto cwd = std::filesystem::current_path(ec);
    if (!ec) starts.push_back(cwd);
#ifdef RFCAM_RIG_SOURCE_DIR
    starts.emplace_back(RFCAM_RIG_SOURCE_DIR);
#endif
    for (auto dir : starts) {
        // Walk up: the repo has ../shared beside it (CI: a fresh clone with shared/ next to it).
        for (int up = 0; up < 12 && !dir.empty(); ++up) {
            const auto cand = dir / "shared" / "data" / "middlebury";
            if (has_middlebury(cand)) return cand.string();
            const auto cand2 = dir / "data" / "middlebury";
            if (has_middlebury(cand2)) return cand2.string();
            if (dir == dir.parent_path()) break;
            dir = dir.parent_path();
        }
    }
    return {};
}

std::string scene_from_disparity(std::string name, const Plane<std::uint8_t>& disparity, double disparity_scale,
                                 const ColorImage& image, int width, int height, double baseline_mm,
                                 Scene& out) {
    const int sw = disparity.width(), sh = disparity.height();
    if (sw != image.width || sh != image.height)
        return name + ": disparity is " + std::to_string(sw) + "x" + std::to_string(sh) + " but the image is " +
               std::to_string(image.width) + "x" + std::to_string(image.height);
    if (auto e = check_size(width, height); !e.empty()) return name + ": " + e;
    if (!(disparity_scale > 0.0) || !(baseline_mm > 0.0)) return name + ": disparity scale and baseline must be > 0";
    // Fill unknown (0) disparities from the farther (smaller) neighbour along the row.
    Plane<float> d(sw, sh);
    int min_valid = 256;
    for (int y = 0; y < sh; ++y)
        for (int x = 0; x < sw; ++x)
            if (disparity.at(x, y) > 0) min_valid = std::min<int>(min_valid, disparity.at(x, y));
    if (min_valid == 256) return name + ": the disparity map has no valid (non-zero) pixel";
    for (int y = 0; y < sh; ++y) {
        for (int x = 0; x < sw;) {
            if (disparity.at(x, y) > 0) {
                d.at(x, y) = disparity.at(x, y);
                ++x;
                continue;
            }
            int e = x;
            while (e < sw && disparity.at(e, y) == 0) ++e;
            const int left = x > 0 ? disparity.at(x - 1, y) : 0, right = e < sw ? disparity.at(e, y) : 0;
            int fill = left && right ? std::min(left, right) : std::max(left, right);
            if (fill == 0) fill = min_valid;
            for (int k = x; k < e; ++k) d.at(k, y) = static_cast<float>(fill);
            x = e;
        }
    }
    out = Scene{};
    out.name = std::move(name);
    out.camera = Camera::for_size(width, height);
    out.depth_mm.resize(width, height);
    for (auto& a : out.albedo) a.resize(width, height);
    const double sx = double(sw) / width, sy = double(sh) / height;
    const double fb = out.camera.focal_px * baseline_mm;
    for (int y = 0; y < height; ++y)
        for (int x = 0; x < width; ++x) {
            // Depth: nearest sample (interpolating across an edge would invent
            // surfaces); disparity in output pixels scales with the width.
            const int qx = std::clamp(static_cast<int>((x + 0.5) * sx), 0, sw - 1);
            const int qy = std::clamp(static_cast<int>((y + 0.5) * sy), 0, sh - 1);
            const double disp_px = d.at(qx, qy) / disparity_scale / sx;
            out.depth_mm.at(x, y) = static_cast<float>(fb / disp_px);
            // Albedo: bilinear, sRGB decoded to linear.
            const double fx = std::clamp((x + 0.5) * sx - 0.5, 0.0, sw - 1.0);
            const double fy = std::clamp((y + 0.5) * sy - 0.5, 0.0, sh - 1.0);
            const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
            const int x1 = std::min(x0 + 1, sw - 1), y1 = std::min(y0 + 1, sh - 1);
            const double ax = fx - x0, ay = fy - y0;
            const std::uint8_t* p00 = image.pixels.data() + (static_cast<std::size_t>(y0) * sw + x0) * 3;
            const std::uint8_t* p10 = image.pixels.data() + (static_cast<std::size_t>(y0) * sw + x1) * 3;
            const std::uint8_t* p01 = image.pixels.data() + (static_cast<std::size_t>(y1) * sw + x0) * 3;
            const std::uint8_t* p11 = image.pixels.data() + (static_cast<std::size_t>(y1) * sw + x1) * 3;
            for (std::size_t c = 0; c < 3; ++c) {
                const double v = (1 - ay) * ((1 - ax) * p00[c] + ax * p10[c]) + ay * ((1 - ax) * p01[c] + ax * p11[c]);
                // The photo carries its own lighting; keep it as texture but
                // below 0.9 so that the rig's light, not the photo, saturates.
                out.albedo[c].at(x, y) = static_cast<float>(0.9 * srgb_to_linear(v / 255.0));
            }
        }
    out.ensure_normals(2);
    return {};
}

std::string make_scene(const SceneRequest& req, Scene& out) {
    if (!is_scene_name(req.name)) {
        std::string names;
        for (const SceneInfo& s : kCatalog) names += (names.empty() ? "" : ", ") + std::string(s.name);
        return "unknown scene '" + req.name + "' (" + names + ")";
    }
    if (req.name != "cones" && req.name != "teddy") {
        if (auto e = check_size(req.width, req.height); !e.empty()) return e;
        return make_procedural_scene(req, out);
    }
    const std::string dir = req.data_dir.empty() ? found_data_dir() : req.data_dir;
    if (dir.empty())
        return "scene '" + req.name +
               "': Middlebury data not found (set --data-dir or RFCAM_MIDDLEBURY_DIR to the folder holding cones/ and teddy/)";
    const std::string base = (std::filesystem::path(dir) / req.name).string();
    std::string info;
    if (auto e = read_text(base + "/info.txt", info); !e.empty()) return e;
    std::istringstream is(info);
    double scale = 0.0;
    if (!(is >> scale) || !(scale > 0.0)) return base + "/info.txt: first line must be the disparity scale (> 0)";
    Plane<std::uint8_t> disp;
    if (auto e = load_gray_image(base + "/groundtruth.png", disp); !e.empty()) return e;
    ColorImage img;
    if (auto e = load_color_image(base + "/imL.png", img); !e.empty()) return e;
    const int w = req.size_given ? req.width : disp.width();
    const int h = req.size_given ? req.height : disp.height();
    return scene_from_disparity(req.name, disp, scale, img, w, h, req.baseline_mm, out);
}

} // namespace rfcam::sim
