// SPDX-License-Identifier: MIT
// Scalar reference extractors: Algorithms 1 and 2 of the paper and the
// conventional and Feris baselines, sharing traversal, NMS and hysteresis.
#include "rfcam/pipeline/extractor.hpp"

#include "rfcam/pipeline/confidence.hpp"
#include "rfcam/pipeline/directional.hpp"
#include "rfcam/pipeline/hsv.hpp"
#include "rfcam/pipeline/hysteresis.hpp"
#include "directions.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

namespace rfcam {

std::string_view method_name(Method m) {
    switch (m) {
    case Method::TwoShot: return "two-shot";
    case Method::TwoShotPaper: return "two-shot-paper";
    case Method::SingleShot: return "single-shot";
    case Method::Conventional: return "conventional";
    case Method::Feris: return "feris";
    case Method::Canny: return "canny";
    }
    return "unknown";
}

bool parse_method(std::string_view name, Method& out) {
    for (Method m : kAllMethods)
        if (method_name(m) == name) return out = m, true;
    return false;
}

std::string method_names() {
    std::string s;
    for (Method m : kAllMethods) s += (s.empty() ? "" : ", ") + std::string(method_name(m));
    return s;
}

using detail::Direction;
using detail::flash_directions;
using detail::label_steps;
using detail::led_directions;

namespace {

std::string size_text(const ColorView& v) {
    return std::to_string(v.width) + "x" + std::to_string(v.height);
}

/// Checks that `v` is present and has the reference size.
std::string check_input(const ColorView& v, const char* what, const ColorView& ref) {
    if (v.empty()) return std::string("missing ") + what + " image";
    if (v.width < 3 || v.height < 3) return std::string(what) + " image is smaller than 3x3";
    if (v.width != ref.width || v.height != ref.height)
        return std::string(what) + " image is " + size_text(v) + ", expected " + size_text(ref);
    return {};
}

void ensure(Plane<float>& p, int w, int h) {
    if (p.width() != w || p.height() != h) p.resize(w, h);
}
void ensure(Plane<std::uint8_t>& p, int w, int h) {
    if (p.width() != w || p.height() != h) p.resize(w, h);
}

/// Shared steps 4-8: per direction, Sobel along the normal, NMS, the color
/// check on the k pixels on the shadow side, keeping per pixel the direction
/// with the strongest response; then hysteresis over all candidates.
class DirectionalCore {
public:
    using ColorCheck = std::function<bool(const Direction&, int x, int y)>;

    explicit DirectionalCore(bool thin) : thin_(thin) {}

    void reset(int w, int h, EdgeMap& out) {
        for (Plane<float>* p : {&gx_, &gy_, &m_, &nms_}) ensure(*p, w, h);
        ensure(across_, w, h);
        ensure(out.labels, w, h);
        ensure(out.strength, w, h);
        out.labels.fill(0);
        out.strength.fill(0.0f);
    }

    void gradients(ConstFloatView confidence) {
        sobel(confidence, gx_.view(), gy_.view());
        if (thin_) gradient_nms(gx_.view(), gy_.view(), across_.view());
    }

    void direction(const Direction& d, float low, const ColorCheck& check, EdgeMap& out) {
        directional_nms(gx_.view(), gy_.view(), d.normal, m_.view(), nms_.view());
        const int w = nms_.width(), h = nms_.height();
        for (int y = 0; y < h; ++y) {
            for (int x = 0; x < w; ++x) {
                const float s = nms_.at(x, y);
                if (s < low || s <= out.strength.at(x, y)) continue;
                if (thin_ && !across_.at(x, y)) continue;
                if (check && !check(d, x, y)) continue;
                out.strength.at(x, y) = s;
                out.labels.at(x, y) = d.label;
            }
        }
    }

    void finish(const Hysteresis& hy, EdgeMap& out, const ChainTest* chains = nullptr) {
        hysteresis(out.labels.view(), out.strength.view(), hy.low, hy.high, hyst_, chains, out.confidence.view());
    }

private:
    bool thin_;
    Plane<float> gx_, gy_, m_, nms_;
    Plane<std::uint8_t> across_; // gradient_nms() result
    HysteresisScratch hyst_;
};

/// True when the k pixels on the shadow side of (x, y) all satisfy `ok`.
template <class Ok> bool shadow_side(int w, int h, const Direction& d, int x, int y, int k, Ok ok) {
    const Vec2 step = traversal_step(d.normal);
    for (int i = 1; i <= k; ++i) {
        int qx, qy;
        if (!step_pixel(w, h, x, y, step, i, qx, qy) || !ok(qx, qy)) return false;
    }
    return true;
}

/// Step 6's hue test at pixel (x, y) of `p`: the hue is strictly within
/// `tol` of the direction's shadow hue (its complement when `m2`). A pixel
/// without chroma has no hue and never passes.
struct HueTest {
    HsPlane model = HsPlane::Hsv;
    double tol_deg = 90.0;
    float cos_tol = 0.0f; // Hexagon: cos(angle) > cos(tol), see hexagon_hue_within

    HueTest(HsPlane m, double tol) : model(m), tol_deg(tol), cos_tol(hue_cos_tolerance(tol)) {}

    bool operator()(const HsvPlanes& p, int x, int y, const Direction& d, bool m2) const {
        if (model == HsPlane::Hexagon)
            return hexagon_hue_within(p.x.at(x, y), p.y.at(x, y), m2 ? -d.hue_x : d.hue_x,
                                      m2 ? -d.hue_y : d.hue_y, cos_tol);
        return p.s.at(x, y) > 0.0f &&
               angle_distance_deg(p.h.at(x, y), d.shadow_hue_deg + (m2 ? 180.0 : 0.0)) < tol_deg;
    }
};

class RainbowExtractor final : public Extractor {
public:
    RainbowExtractor(Method m, const Rig& rig, const ExtractorParams& p)
        : method_(m), dirs_(led_directions(rig)), p_(p), core_(p.thin),
          chains_(two_params().chains, label_steps(dirs_)) {}

    Method method() const override { return method_; }

    std::string extract(const Frames& in, EdgeMap& out) override {
        if (auto e = check_input(in.m1, "M1", in.m1); !e.empty()) return e;
        const bool two = is_two_shot(method_);
        if (two)
            if (auto e = check_input(in.m2, "M2", in.m1); !e.empty()) return e;
        const int w = in.m1.width, h = in.m1.height;
        ensure(out.confidence, w, h);
        if (method_ == Method::TwoShot) {
            light_planes(in.m1, in.m2, out.confidence.view());
        } else {
            const HsPlane model = two ? p_.two_shot_paper.hs_plane : p_.single_shot.hs_plane;
            const float floor = two ? p_.two_shot_paper.dark_floor : p_.single_shot.dark_floor;
            if (two && p_.two_shot_paper.normalize) {
                m1_.compute_normalized(in.m1, in.m2, model, floor);
                m2_.compute_normalized(in.m2, in.m1, model, floor);
            } else {
                m1_.compute(in.m1, model, floor);
                if (two) m2_.compute(in.m2, model, floor);
            }
            if (two) {
                two_shot_confidence(m1_, m2_, out.confidence.view());
            } else {
                single_shot_confidence(m1_, out.confidence.view());
            }
        }
        core_.reset(w, h, out);
        core_.gradients(out.confidence.view());
        for (const Direction& d : dirs_) {
            if (two) {
                const TwoShotParams& t = two_params();
                const HueTest hue(method_ == Method::TwoShot ? HsPlane::Hexagon : t.hs_plane, t.hue_tolerance_deg);
                core_.direction(d, t.thresholds().low, [&](const Direction& dd, int x, int y) {
                    return shadow_side(w, h, dd, x, y, t.k, [&](int qx, int qy) {
                        return hue(m1_, qx, qy, dd, false) && hue(m2_, qx, qy, dd, true);
                    });
                }, out);
            } else {
                const SingleShotParams& s = p_.single_shot;
                const HueTest hue(s.hs_plane, s.hue_tolerance_deg);
                core_.direction(d, s.hysteresis.low, [&](const Direction& dd, int x, int y) {
                    return shadow_side(w, h, dd, x, y, s.k, [&](int qx, int qy) {
                        return m1_.s.at(qx, qy) > s.min_saturation && hue(m1_, qx, qy, dd, false);
                    });
                }, out);
            }
        }
        core_.finish(two ? two_params().thresholds() : p_.single_shot.hysteresis, out, two ? &chains_ : nullptr);
        return {};
    }

private:
    [[nodiscard]] const TwoShotParams& two_params() const {
        return method_ == Method::TwoShot ? p_.two_shot : p_.two_shot_paper;
    }

    /// Method::TwoShot: the light's chroma of every pixel into the planes
    /// the color check reads (M1: (a, b); M2: (-a, -b), its complement) and
    /// the noise-aware confidence.
    void light_planes(const ColorView& m1, const ColorView& m2, FloatView conf) {
        const int w = m1.width, h = m1.height;
        for (HsvPlanes* hp : {&m1_, &m2_}) {
            for (Plane<float>* p : {&hp->h, &hp->s, &hp->v, &hp->x, &hp->y})
                if (p->width() != w || p->height() != h) p->resize(w, h);
            hp->model = HsPlane::Hexagon;
        }
        const NoiseAware k = NoiseAware::from(p_.two_shot);
        for (Plane<float>* p : {&ra_, &rb_, &rv_[0], &rv_[1], &rv_[2]})
            if (p->width() != w || p->height() != h) p->resize(w, h);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                std::uint8_t a[3], b[3];
                m1.rgb(x, y, a[0], a[1], a[2]);
                m2.rgb(x, y, b[0], b[1], b[2]);
                float f1[3], f2[3];
                for (int c = 0; c < 3; ++c) f1[c] = static_cast<float>(a[c]), f2[c] = static_cast<float>(b[c]);
                const LightChroma c = light_chroma(f1, f2, k);
                ra_.at(x, y) = c.a, rb_.at(x, y) = c.b;
                for (int i = 0; i < 3; ++i) rv_[i].at(x, y) = c.rv[i];
            }
        // The (1 2 1) x (1 2 1) sums (variances: (1 4 1) x (1 4 1)), rows first, borders replicated; light_sharper()
        // adds the centre pixel's own values for its sharp estimate.
        auto sum3 = [&](const Plane<float>& p, int x, int y, float mid) {
            auto col = [&](int xx) {
                xx = std::clamp(xx, 0, w - 1);
                return (p.at(xx, std::max(y - 1, 0)) + mid * p.at(xx, y)) + p.at(xx, std::min(y + 1, h - 1));
            };
            return (col(x - 1) + mid * col(x)) + col(x + 1);
        };
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                float sv[3], vc[3];
                for (int i = 0; i < 3; ++i) sv[i] = sum3(rv_[i], x, y, 4.0f), vc[i] = rv_[i].at(x, y);
                // The lines through (x, y): horizontal, vertical, down-right, up-right; (p- + centre) + p+.
                static constexpr int kLineStep[4][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}};
                LightLines lines;
                if (k.lines)
                    for (int i = 0; i < 4; ++i) {
                        const int xm = std::clamp(x - kLineStep[i][0], 0, w - 1), ym = std::clamp(y - kLineStep[i][1], 0, h - 1);
                        const int xp = std::clamp(x + kLineStep[i][0], 0, w - 1), yp = std::clamp(y + kLineStep[i][1], 0, h - 1);
                        lines.la[i] = (ra_.at(xm, ym) + ra_.at(x, y)) + ra_.at(xp, yp);
                        lines.lb[i] = (rb_.at(xm, ym) + rb_.at(x, y)) + rb_.at(xp, yp);
                        for (int c = 0; c < 3; ++c) lines.lv[i][c] = (rv_[c].at(xm, ym) + rv_[c].at(x, y)) + rv_[c].at(xp, yp);
                    }
                const LightEstimate e = light_sharper(sum3(ra_, x, y, 2.0f), sum3(rb_, x, y, 2.0f), sv, ra_.at(x, y),
                                                      rb_.at(x, y), vc, k, k.lines ? &lines : nullptr);
                m1_.x.at(x, y) = e.a, m1_.y.at(x, y) = e.b;
                m2_.x.at(x, y) = -e.a, m2_.y.at(x, y) = -e.b;
                conf.at(x, y) = e.confidence;
            }
    }

    Method method_;
    std::vector<Direction> dirs_;
    ExtractorParams p_;
    DirectionalCore core_;
    ChainTest chains_; // two-shot methods: weak groups kept as narrow shadows' edges
    HsvPlanes m1_, m2_;
    Plane<float> ra_, rb_;  // Method::TwoShot: the light's chroma per pixel
    Plane<float> rv_[3];    // and its channels' variances
};

/// Mean of the three channels in [0, 1].
float intensity(const ColorView& v, int x, int y) {
    std::uint8_t r, g, b;
    v.rgb(x, y, r, g, b);
    return (static_cast<float>(r) + static_cast<float>(g) + static_cast<float>(b)) * (1.0f / 765.0f);
}

/// Raskar et al.: I_i^s = I_i - A, I_max = max_i I_i^s, R_i = I_i^s / I_max;
/// the shadow confidence of flash i is 1 - R_i. No color check.
class ConventionalExtractor final : public Extractor {
public:
    ConventionalExtractor(const Rig& rig, const ExtractorParams& p)
        : n_(rig.size()), dirs_(flash_directions(rig)), p_(p.conventional), core_(p.thin) {}

    Method method() const override { return Method::Conventional; }

    std::string extract(const Frames& in, EdgeMap& out) override {
        if (static_cast<int>(in.flashes.size()) != n_)
            return "conventional needs " + std::to_string(n_) + " flash images (one per LED), got " +
                   std::to_string(in.flashes.size());
        const ColorView& ref = in.flashes[0];
        for (std::size_t i = 0; i < in.flashes.size(); ++i) {
            const std::string what = "flash " + std::to_string(i);
            if (auto e = check_input(in.flashes[i], what.c_str(), ref); !e.empty()) return e;
        }
        const bool ambient = !in.ambient.empty();
        if (ambient)
            if (auto e = check_input(in.ambient, "ambient", ref); !e.empty()) return e;
        const int w = ref.width, h = ref.height;
        flash_.resize(static_cast<std::size_t>(n_));
        for (auto& f : flash_) ensure(f, w, h);
        ensure(max_, w, h);
        ensure(conf_, w, h);
        ensure(out.confidence, w, h);
        max_.fill(0.0f);
        for (int i = 0; i < n_; ++i) {
            for (int y = 0; y < h; ++y) {
                for (int x = 0; x < w; ++x) {
                    float v = intensity(in.flashes[static_cast<std::size_t>(i)], x, y);
                    if (ambient) v = std::max(0.0f, v - intensity(in.ambient, x, y));
                    flash_[static_cast<std::size_t>(i)].at(x, y) = v;
                    max_.at(x, y) = std::max(max_.at(x, y), v);
                }
            }
        }
        core_.reset(w, h, out);
        out.confidence.fill(0.0f);
        constexpr float kDark = 1.0f / 255.0f; // below one code value: no evidence
        for (int i = 0; i < n_; ++i) {
            for (int y = 0; y < h; ++y) {
                for (int x = 0; x < w; ++x) {
                    const float mx = max_.at(x, y);
                    const float r = mx > kDark ? flash_[static_cast<std::size_t>(i)].at(x, y) / mx : 1.0f;
                    conf_.at(x, y) = 1.0f - r;
                    out.confidence.at(x, y) = std::max(out.confidence.at(x, y), 1.0f - r);
                }
            }
            core_.gradients(conf_.view());
            core_.direction(dirs_[static_cast<std::size_t>(i)], p_.hysteresis.low, nullptr, out);
        }
        core_.finish(p_.hysteresis, out);
        return {};
    }

private:
    int n_;
    std::vector<Direction> dirs_;
    ConventionalParams p_;
    std::vector<Plane<float>> flash_;
    Plane<float> max_, conf_;
    DirectionalCore core_;
};

/// Feris et al.: an RGB flash image (LEDs red, green, blue) and a white one.
/// Each channel of the intensity-normalized images is divided; in LED i's
/// shadow its own channel drops: confidence 1 - ratio. Color check on M1.
class FerisExtractor final : public Extractor {
public:
    FerisExtractor(const Rig& rig, const ExtractorParams& p, std::vector<int> channels)
        : dirs_(flash_directions(rig)), channel_(std::move(channels)), p_(p.feris), core_(p.thin) {}

    Method method() const override { return Method::Feris; }

    std::string extract(const Frames& in, EdgeMap& out) override {
        if (auto e = check_input(in.m1, "RGB flash (M1)", in.m1); !e.empty()) return e;
        if (auto e = check_input(in.white, "white", in.m1); !e.empty()) return e;
        const int w = in.m1.width, h = in.m1.height;
        m1_.compute(in.m1);
        ensure(conf_, w, h);
        ensure(out.confidence, w, h);
        core_.reset(w, h, out);
        out.confidence.fill(0.0f);
        constexpr float kDark = 3.0f;
        for (std::size_t i = 0; i < dirs_.size(); ++i) {
            const int c = channel_[i];
            for (int y = 0; y < h; ++y) {
                for (int x = 0; x < w; ++x) {
                    std::uint8_t a[3], b[3];
                    in.m1.rgb(x, y, a[0], a[1], a[2]);
                    in.white.rgb(x, y, b[0], b[1], b[2]);
                    const float sa = static_cast<float>(a[0] + a[1] + a[2]);
                    const float sb = static_cast<float>(b[0] + b[1] + b[2]);
                    float conf = 0.0f;
                    if (sa > kDark && sb > kDark && b[c] > 0) {
                        const float ratio = (a[c] / sa) / (b[c] / sb);
                        conf = std::clamp(1.0f - ratio, 0.0f, 1.0f);
                    }
                    conf_.at(x, y) = conf;
                    out.confidence.at(x, y) = std::max(out.confidence.at(x, y), conf);
                }
            }
            core_.gradients(conf_.view());
            const HueTest hue(HsPlane::Hsv, p_.hue_tolerance_deg);
            core_.direction(dirs_[i], p_.hysteresis.low, [&](const Direction& dd, int x, int y) {
                return shadow_side(w, h, dd, x, y, p_.k, [&](int qx, int qy) { return hue(m1_, qx, qy, dd, false); });
            }, out);
        }
        core_.finish(p_.hysteresis, out);
        return {};
    }

private:
    std::vector<Direction> dirs_;
    std::vector<int> channel_; // per LED: 0 red, 1 green, 2 blue
    FerisParams p_;
    HsvPlanes m1_;
    Plane<float> conf_;
    DirectionalCore core_;
};

} // namespace

std::unique_ptr<Extractor> make_reference_extractor(Method m, const Rig& rig,
                                                    const ExtractorParams& params, std::string& error) {
    error = rig.validate();
    if (!error.empty()) return nullptr;
    switch (m) {
    case Method::TwoShot:
    case Method::TwoShotPaper:
    case Method::SingleShot: return std::make_unique<RainbowExtractor>(m, rig, params);
    case Method::Conventional: return std::make_unique<ConventionalExtractor>(rig, params);
    case Method::Feris: {
        // Each LED must be a pure primary, one of each: hue 0 (R), 120 (G), 240 (B).
        std::vector<int> channels;
        int seen = 0;
        for (const Led& l : rig.leds) {
            const double hue = wrap_deg(l.hue_deg);
            int c = -1;
            for (int k = 0; k < 3; ++k)
                if (angle_distance_deg(hue, 120.0 * k) < 1e-6) c = k;
            if (c < 0 || (seen & (1 << c))) {
                error = "feris needs a rig of 3 LEDs with hue_deg 0, 120 and 240 (red, green, blue)";
                return nullptr;
            }
            seen |= 1 << c;
            channels.push_back(c);
        }
        if (channels.size() != 3) {
            error = "feris needs a rig of 3 LEDs with hue_deg 0, 120 and 240 (red, green, blue)";
            return nullptr;
        }
        return std::make_unique<FerisExtractor>(rig, params, std::move(channels));
    }
    case Method::Canny: error = "canny is provided by make_canny_extractor (rfcam_pipeline_cv)"; return nullptr;
    }
    error = "unknown method";
    return nullptr;
}

} // namespace rfcam
