// SPDX-License-Identifier: MIT
// Canny baseline on the gray M1, through OpenCV.
#include "rfcam/pipeline/canny.hpp"

#include "rfcam/pipeline/fast.hpp"

#include <cstring>
#include <opencv2/imgproc.hpp>

namespace rfcam {

namespace {

class CannyExtractor final : public Extractor {
public:
    explicit CannyExtractor(const CannyParams& p) : p_(p) {}
    Method method() const override { return Method::Canny; }
    std::string implementation() const override { return "opencv"; }

    std::string extract(const Frames& in, EdgeMap& out) override {
        if (in.m1.empty()) return "missing M1 image";
        const cv::Mat color(in.m1.height, in.m1.width, CV_8UC3, const_cast<std::uint8_t*>(in.m1.data),
                            static_cast<std::size_t>(in.m1.stride));
        cv::cvtColor(color, gray_, in.m1.order == ChannelOrder::RGB ? cv::COLOR_RGB2GRAY : cv::COLOR_BGR2GRAY);
        cv::Canny(gray_, edges_, p_.low, p_.high, p_.aperture);
        const int w = in.m1.width, h = in.m1.height;
        for (Plane<float>* pl : {&out.strength, &out.confidence})
            if (pl->width() != w || pl->height() != h) pl->resize(w, h);
        if (out.labels.width() != w || out.labels.height() != h) out.labels.resize(w, h);
        for (int y = 0; y < h; ++y) {
            const std::uint8_t* e = edges_.ptr(y);
            const std::uint8_t* g = gray_.ptr(y);
            for (int x = 0; x < w; ++x) {
                out.labels.at(x, y) = e[x] ? 255 : 0;
                out.strength.at(x, y) = e[x] ? 1.0f : 0.0f;
                out.confidence.at(x, y) = g[x] * (1.0f / 255.0f);
            }
        }
        return {};
    }

private:
    CannyParams p_;
    cv::Mat gray_, edges_;
};

} // namespace

std::unique_ptr<Extractor> make_canny_extractor(const CannyParams& params) {
    return std::make_unique<CannyExtractor>(params);
}

std::unique_ptr<Extractor> make_extractor(Method m, const Rig& rig, const ExtractorParams& params,
                                          std::string& error, Implementation impl) {
    error.clear();
    if (m == Method::Canny) return make_canny_extractor(params.canny);
    if (impl == Implementation::Fast) {
        // Where the fast path does not implement this method or configuration
        // (conventional, Feris, another plane, a larger ring), the reference
        // does; its refusal is not an error.
        std::string why;
        if (auto fast = make_fast_extractor(m, rig, params, FastOptions{}, why)) return fast;
    }
    return make_reference_extractor(m, rig, params, error);
}

} // namespace rfcam
