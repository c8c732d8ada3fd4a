// SPDX-License-Identifier: MIT
// Layer composition and JPEG encoding for the HTTP server.
#include "http_render.hpp"

#include "edge_vis.hpp"

#include <algorithm>
#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <jpeglib.h>

namespace rfcam::daemon {

std::string parse_layers(std::string_view list, unsigned& layers) {
    layers = 0;
    if (list.empty()) return "no layer given (edges, m1, confidence)";
    std::size_t pos = 0;
    while (pos <= list.size()) {
        const std::size_t comma = std::min(list.find(',', pos), list.size());
        const std::string_view name = list.substr(pos, comma - pos);
        if (name == "edges") layers |= LAYER_EDGES;
        else if (name == "m1") layers |= LAYER_M1;
        else if (name == "confidence") layers |= LAYER_CONFIDENCE;
        else {
            std::string shown;
            for (char ch : name.substr(0, 32)) shown += (ch >= 0x20 && ch < 0x7f) ? ch : '?';
            layers = 0;
            return "unknown layer '" + shown + "' (edges, m1, confidence)";
        }
        pos = comma + 1;
    }
    return {};
}

ColorImage render_layers(const EdgeFrame& f, const Rig& rig, unsigned layers, bool dilate) {
    const int w = f.labels.width(), h = f.labels.height();
    const bool edges = (layers & LAYER_EDGES) != 0;
    ColorImage bg(w, h);
    std::fill(bg.pixels.begin(), bg.pixels.end(), std::uint8_t{0});
    if ((layers & LAYER_M1) && f.m1.width == w && f.m1.height == h)
        bg.pixels.assign(f.m1.pixels.begin(), f.m1.pixels.end());
    if ((layers & LAYER_CONFIDENCE) && f.confidence.width() == w && f.confidence.height() == h) {
        const Plane<std::uint8_t> g = confidence_to_gray(f.confidence.view(), 1.0f);
        // Over the (dimmed, when edges are drawn) M1: the confidence must stay visible.
        const float m1_scale = edges ? 0.35f : 1.0f;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                std::uint8_t* p = bg.at(x, y);
                const std::uint8_t c = g.at(x, y);
                for (int k = 0; k < 3; ++k) {
                    const auto m = static_cast<std::uint8_t>(std::lround(static_cast<float>(p[k]) * m1_scale));
                    p[k] = std::max(m, c);
                }
            }
        if (!edges) return bg;
        // Already dimmed: the edges go over it as it is.
        return render_edges(bg.view(), f.labels.view(), rig, 1.0f, dilate);
    }
    if (!edges) return bg;
    return render_edges(bg.view(), f.labels.view(), rig, 0.35f, dilate);
}

namespace {

struct JpegError {
    jpeg_error_mgr mgr;
    std::jmp_buf jump;
    char message[JMSG_LENGTH_MAX];
};

void on_jpeg_error(j_common_ptr cinfo) {
    auto* e = reinterpret_cast<JpegError*>(cinfo->err);
    (*cinfo->err->format_message)(cinfo, e->message);
    std::longjmp(e->jump, 1);
}

} // namespace

std::string jpeg_encode(const ColorImage& image, int quality, std::vector<std::uint8_t>& out) {
    if (image.width <= 0 || image.height <= 0) return "jpeg: empty image";
    jpeg_compress_struct cinfo{};
    JpegError err{};
    cinfo.err = jpeg_std_error(&err.mgr);
    err.mgr.error_exit = on_jpeg_error;
    unsigned char* buffer = nullptr;
    unsigned long size = 0;
    if (setjmp(err.jump)) {
        jpeg_destroy_compress(&cinfo);
        std::free(buffer);
        return std::string("jpeg: ") + err.message;
    }
    jpeg_create_compress(&cinfo);
    jpeg_mem_dest(&cinfo, &buffer, &size);
    cinfo.image_width = static_cast<JDIMENSION>(image.width);
    cinfo.image_height = static_cast<JDIMENSION>(image.height);
    cinfo.input_components = 3;
    cinfo.in_color_space = JCS_RGB;
    jpeg_set_defaults(&cinfo);
    jpeg_set_quality(&cinfo, std::clamp(quality, 1, 100), TRUE);
    for (int c = 0; c < cinfo.num_components; ++c) cinfo.comp_info[c].h_samp_factor = cinfo.comp_info[c].v_samp_factor = 1;
    cinfo.dct_method = JDCT_ISLOW;
    jpeg_start_compress(&cinfo, TRUE);
    const auto stride = static_cast<std::size_t>(image.width) * 3;
    while (cinfo.next_scanline < cinfo.image_height) {
        JSAMPROW row = const_cast<JSAMPROW>(image.pixels.data() + cinfo.next_scanline * stride);
        jpeg_write_scanlines(&cinfo, &row, 1);
    }
    jpeg_finish_compress(&cinfo);
    out.assign(buffer, buffer + size);
    jpeg_destroy_compress(&cinfo);
    std::free(buffer);
    return {};
}

} // namespace rfcam::daemon
