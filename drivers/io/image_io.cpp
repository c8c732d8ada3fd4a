// SPDX-License-Identifier: MIT
// Image I/O: PNG through libpng both ways; JPEG and BMP through the decoder
// image_io_cv.cpp registers (OpenCV), where a program links it. Files are read
// whole first so errors can say what failed.
#include "image_io.hpp"
#include "read_file.hpp"

#include <cstring>
#include <fstream>
#include <iterator>
#include <png.h>
#include <zlib.h>
#include <vector>

namespace rfcam {

namespace {

OtherImageDecoder g_other_decoder = nullptr;

constexpr unsigned char kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

/// Whether the bytes start with the PNG signature.
bool is_png(std::span<const unsigned char> b) { return b.size() >= 8 && std::memcmp(b.data(), kPngSignature, 8) == 0; }

std::uint32_t be32(const unsigned char* p) {
    return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}
std::uint32_t le32(const unsigned char* p) {
    return std::uint32_t{p[0]} | (std::uint32_t{p[1]} << 8) | (std::uint32_t{p[2]} << 16) | (std::uint32_t{p[3]} << 24);
}
std::uint16_t le16(const unsigned char* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }

/// The first SOFn of a JPEG, found as libjpeg finds it: segments in order,
/// bytes between segments skipped up to the next 0xFF (libjpeg warns and
/// goes on), fill bytes 0xFF skipped, SOS or EOI before a SOFn unreadable.
bool jpeg_size(std::span<const unsigned char> b, std::int64_t& width, std::int64_t& height) {
    std::size_t i = 2; // after SOI
    while (i < b.size()) {
        while (i < b.size() && b[i] != 0xFF) ++i; // extraneous bytes
        while (i < b.size() && b[i] == 0xFF) ++i; // fill bytes
        if (i >= b.size()) return false;
        const unsigned char marker = b[i++];
        if (marker == 0x00 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue; // no length
        if (marker == 0xD8 || marker == 0xD9 || marker == 0xDA) return false;                  // SOI, EOI, SOS
        if (b.size() - i < 2) return false;
        const std::size_t len = static_cast<std::size_t>(b[i] << 8 | b[i + 1]);
        if (len < 2 || b.size() - i < len) return false;
        const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
        if (sof) {
            if (len < 8) return false;
            height = b[i + 3] << 8 | b[i + 4];
            width = b[i + 5] << 8 | b[i + 6];
            return true;
        }
        i += len;
    }
    return false;
}

/// A PNG's chunks walked from the signature to IEND: a chunk whose declared
/// length runs past the end of the bytes (or over PNG's 2^31 - 1) is a
/// corrupt or truncated file, refused before libpng sees it, which would
/// allocate that length for an ancillary chunk (tEXt, iCCP, ...) before
/// finding the data missing: 1.6 GB from a 50-byte file. Empty when none does.
std::string png_chunk_problem(std::span<const unsigned char> b) {
    std::size_t pos = 8;
    while (b.size() - pos >= 8) {
        const std::uint32_t len = be32(b.data() + pos);
        char type[5] = {};
        for (int i = 0; i < 4; ++i) {
            const unsigned char c = b[pos + 4 + static_cast<std::size_t>(i)];
            type[i] = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ? static_cast<char>(c) : '?';
        }
        if (len > 0x7FFFFFFFu || len > b.size() - pos - 8)
            return std::string("corrupt or truncated PNG (chunk ") + type + " at byte " + std::to_string(pos) + " declares " +
                   std::to_string(len) + " bytes; the file has " + std::to_string(b.size() - pos - 8) + " after its header)";
        if (std::memcmp(type, "IEND", 4) == 0) break;
        pos += 12 + static_cast<std::size_t>(len);
        if (pos > b.size()) break;
    }
    return {};
}

} // namespace

std::string image_dimensions_problem(std::int64_t width, std::int64_t height) {
    if (width > kMaxImageSide || height > kMaxImageSide || width * height > kMaxImagePixels)
        return "image size " + std::to_string(width) + "x" + std::to_string(height) + " is over the limit (" +
               std::to_string(kMaxImageSide) + " on a side, " + std::to_string(kMaxImagePixels) + " pixels)";
    return {};
}

namespace {

/// What read_png() decodes to: the file's own (gray stays gray, anything
/// else RGB), or gray or RGB whatever the file holds.
enum class PngAs { File, Gray, Rgb };

/// The one PNG reader: libpng's simplified API, which reports problems in
/// `image.message` instead of printing them. The header is read first and
/// its size checked (the limits, then `min_side`) before
/// `storage(width, height, channels)` allocates the pixels; alpha is dropped
/// and 16 bits are reduced to 8. Empty on success, else the problem without a name.
template <class Storage>
std::string read_png(std::span<const unsigned char> bytes, PngAs as, std::uint32_t min_side, Storage&& storage) {
    if (auto p = png_chunk_problem(bytes); !p.empty()) return p;
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_memory(&image, bytes.data(), bytes.size()))
        return std::string("corrupt or truncated PNG (") + image.message + ")";
    const bool gray = as == PngAs::Gray || (as == PngAs::File && (image.format & PNG_FORMAT_FLAG_COLOR) == 0);
    image.format = gray ? PNG_FORMAT_GRAY : PNG_FORMAT_RGB;
    if (auto p = image_dimensions_problem(image.width, image.height); !p.empty()) {
        png_image_free(&image);
        return p;
    }
    if (image.width < min_side || image.height < min_side) {
        png_image_free(&image);
        return "image too small (" + std::to_string(image.width) + "x" + std::to_string(image.height) + ", need at least " +
               std::to_string(min_side) + "x" + std::to_string(min_side) + ")";
    }
    const int width = static_cast<int>(image.width), height = static_cast<int>(image.height), channels = gray ? 1 : 3;
    std::uint8_t* pixels = storage(width, height, channels);
    const png_color black{0, 0, 0};
    if (!png_image_finish_read(&image, &black, pixels, width * channels, nullptr))
        return std::string("corrupt or truncated PNG (") + image.message + ")";
    return {};
}

/// A PNG file as the product reads images: its own format, at least 3x3.
std::string decode_png(const std::string& path, std::span<const unsigned char> bytes, DecodedImage& out) {
    DecodedImage m;
    const std::string problem = read_png(bytes, PngAs::File, 3, [&m](int w, int h, int c) {
        m.width = w, m.height = h, m.channels = c;
        m.pixels.resize(static_cast<std::size_t>(w) * h * c);
        return m.pixels.data();
    });
    if (!problem.empty()) return path + ": " + problem;
    out = std::move(m);
    return {};
}

/// Decodes an image file to 8 bits, gray or RGB: PNG
/// through libpng, JPEG and BMP through the registered decoder, each size
/// checked on the header first.
std::string decode(std::span<const unsigned char> bytes, const std::string& path, DecodedImage& out) {
    if (bytes.empty()) return path + ": empty file";
    if (bytes.size() > kMaxImageFileBytes)
        return path + ": more than " + std::to_string(kMaxImageFileBytes) + " bytes, the most an image file may have";
    if (is_png(bytes)) return decode_png(path, bytes, out);
    if (auto p = image_size_problem(bytes); !p.empty()) return path + ": " + p;
    if (!g_other_decoder)
        return path + ": a JPEG or BMP image; this program reads PNG only (convert it, e.g. with `rfcam`'s tools)";
    DecodedImage m;
    if (auto e = g_other_decoder(bytes, path, m); !e.empty()) return e;
    if (m.width < 3 || m.height < 3) return path + ": image too small (" + std::to_string(m.width) + "x" +
                                            std::to_string(m.height) + ", need at least 3x3)";
    out = std::move(m);
    return {};
}

std::string decode_file(const std::string& path, DecodedImage& out) {
    std::vector<unsigned char> bytes;
    if (auto err = read_file_at_most(path, kMaxImageFileBytes, "an image file", bytes); !err.empty()) return err;
    return decode(bytes, path, out);
}

std::string write_file(const std::string& path, const std::vector<std::uint8_t>& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) return path + ": cannot create (" + std::strerror(errno) + ")";
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) return path + ": write error";
    return {};
}

void png_write_bytes(png_structp png, png_bytep data, png_size_t n) {
    auto* out = static_cast<std::vector<std::uint8_t>*>(png_get_io_ptr(png));
    out->insert(out->end(), data, data + n);
}
void png_flush_nothing(png_structp) {}
[[noreturn]] void png_error_to_text(png_structp png, png_const_charp message) {
    *static_cast<std::string*>(png_get_error_ptr(png)) = message;
    png_longjmp(png, 1);
}
void png_warning_ignored(png_structp, png_const_charp) {}

/// A PNG of 8-bit gray, 8-bit RGB or 16-bit gray (host order) rows into
/// memory through libpng. When `fast`, zlib level 1 with one filter and
/// run-length matching (see below), else libpng's defaults.
std::string png_to_memory(int width, int height, int color_type, int bit_depth, const std::uint8_t* pixels,
                          std::ptrdiff_t row_bytes, bool fast, std::vector<std::uint8_t>& out) {
    if (width <= 0 || height <= 0 || !pixels) return "PNG encoding failed (empty image)";
    std::string problem;
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &problem, png_error_to_text, png_warning_ignored);
    if (!png) return "PNG encoding failed (out of memory)";
    png_infop info = png_create_info_struct(png);
    if (!info) {
        png_destroy_write_struct(&png, nullptr);
        return "PNG encoding failed (out of memory)";
    }
    out.clear();
    // Nothing with a destructor lives in this frame past this point (libpng longjmps here).
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return "PNG encoding failed (" + problem + ")";
    }
    png_set_write_fn(png, &out, png_write_bytes, png_flush_nothing);
    if (fast) {
        // One filter (UP) and run-length matching only: on a noisy camera image
        // LZ77's searches find little and libpng's per-row choice among five
        // filters costs more than it saves; label maps are long runs of zeros.
        // Half the time of level 1 with the default filters (640x480: M1 13 ms
        // for 24, labels 0.7 ms for 2.0), and 7 % (M1) to 35 % (labels) smaller.
        png_set_compression_level(png, 1);
        png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_UP);
        png_set_compression_strategy(png, Z_RLE);
        // Run-length matching never reads zlib's hash table, which memLevel
        // sizes (and deflateReset clears) along with the block buffer: a
        // small image gets buffers of its own size, a camera frame the default.
        const std::size_t channels = color_type == PNG_COLOR_TYPE_RGB ? 3 : 1;
        const std::size_t raw = static_cast<std::size_t>(height) * (static_cast<std::size_t>(width) * channels * (bit_depth / 8) + 1);
        int mem_level = 1;
        while (mem_level < 8 && (std::size_t{1} << (mem_level + 6)) < raw) ++mem_level;
        png_set_compression_mem_level(png, mem_level);
    }
    png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), bit_depth, color_type,
                 PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    if (bit_depth == 16) {
        const std::uint16_t one = 1;
        if (*reinterpret_cast<const std::uint8_t*>(&one) == 1) png_set_swap(png); // PNG is big-endian
    }
    for (int y = 0; y < height; ++y) png_write_row(png, const_cast<png_bytep>(pixels + y * row_bytes));
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return {};
}

} // namespace

bool image_header_size(std::span<const unsigned char> b, std::int64_t& width, std::int64_t& height) {
    if (b.size() >= 24 && std::memcmp(b.data(), kPngSignature, 8) == 0) {
        // IHDR comes first (libpng refuses anything else): length 13, then width and height.
        if (be32(b.data() + 8) != 13 || std::memcmp(b.data() + 12, "IHDR", 4) != 0) return false;
        width = be32(b.data() + 16);
        height = be32(b.data() + 20);
        return true;
    }
    if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return jpeg_size(b, width, height);
    if (b.size() >= 26 && b[0] == 'B' && b[1] == 'M') {
        // OpenCV's BMP reader: an info header of 12 bytes (16-bit sizes) or at
        // least 36 (signed 32-bit, a negative height is a top-down image).
        const std::uint32_t info = le32(b.data() + 14);
        if (info == 12) {
            width = le16(b.data() + 18);
            height = le16(b.data() + 20);
            return true;
        }
        if (info < 36 || info > 1024) return false;
        width = static_cast<std::int32_t>(le32(b.data() + 18));
        height = static_cast<std::int32_t>(le32(b.data() + 22));
        if (height < 0) height = -height; // int32 min: 2^31, over the limit
        return width >= 0;
    }
    return false;
}

std::string image_size_problem(std::span<const unsigned char> bytes) {
    std::int64_t w = 0, h = 0;
    if (!image_header_size(bytes, w, h)) return "not a PNG (or other readable image)";
    if (is_png(bytes))
        if (auto p = png_chunk_problem(bytes); !p.empty()) return p;
    return image_dimensions_problem(w, h);
}

void set_other_image_decoder(OtherImageDecoder decoder) { g_other_decoder = decoder; }
OtherImageDecoder other_image_decoder() { return g_other_decoder; }

namespace {

void to_color(const DecodedImage& m, ColorImage& out) {
    ColorImage img(m.width, m.height);
    const std::size_t n = static_cast<std::size_t>(m.width) * m.height;
    if (m.channels == 3) {
        std::memcpy(img.pixels.data(), m.pixels.data(), n * 3);
    } else {
        for (std::size_t i = 0; i < n; ++i)
            img.pixels[3 * i] = img.pixels[3 * i + 1] = img.pixels[3 * i + 2] = m.pixels[i];
    }
    out = std::move(img);
}

/// Color to luma as OpenCV's cvtColor(RGB2GRAY) computes it on 8 bits
/// (0.299, 0.587, 0.114 in 14-bit fixed point, rounded).
void to_gray(const DecodedImage& m, Plane<std::uint8_t>& out) {
    out.resize(m.width, m.height);
    const std::size_t n = static_cast<std::size_t>(m.width) * m.height;
    if (m.channels == 1) {
        std::memcpy(out.data(), m.pixels.data(), n);
        return;
    }
    for (std::size_t i = 0; i < n; ++i) {
        const std::uint8_t* p = &m.pixels[3 * i];
        out.data()[i] = static_cast<std::uint8_t>((p[0] * 4899u + p[1] * 9617u + p[2] * 1868u + (1u << 13)) >> 14);
    }
}

} // namespace

std::string load_color_image(const std::string& path, ColorImage& out) {
    DecodedImage m;
    if (auto err = decode_file(path, m); !err.empty()) return err;
    to_color(m, out);
    return {};
}

std::string load_gray_image(const std::string& path, Plane<std::uint8_t>& out) {
    DecodedImage m;
    if (auto err = decode_file(path, m); !err.empty()) return err;
    to_gray(m, out);
    return {};
}

std::string decode_color_image(std::span<const unsigned char> bytes, const std::string& name, ColorImage& out) {
    DecodedImage m;
    if (auto err = decode(bytes, name, m); !err.empty()) return err;
    to_color(m, out);
    return {};
}

std::string decode_gray_image(std::span<const unsigned char> bytes, const std::string& name, Plane<std::uint8_t>& out) {
    DecodedImage m;
    if (auto err = decode(bytes, name, m); !err.empty()) return err;
    to_gray(m, out);
    return {};
}

namespace {

/// An EDGE_FRAME section before read_png(): a PNG signature, within the file limit.
std::string png_section_problem(std::span<const unsigned char> bytes) {
    if (!is_png(bytes)) return "not a PNG";
    if (bytes.size() > kMaxImageFileBytes) return "more than " + std::to_string(kMaxImageFileBytes) + " bytes";
    return {};
}

} // namespace

std::string decode_png_gray(std::span<const unsigned char> bytes, Plane<std::uint8_t>& out) {
    if (auto p = png_section_problem(bytes); !p.empty()) return p;
    return read_png(bytes, PngAs::Gray, 1, [&out](int w, int h, int) {
        out.resize(w, h);
        return out.data();
    });
}

std::string decode_png_rgb(std::span<const unsigned char> bytes, ColorImage& out) {
    if (auto p = png_section_problem(bytes); !p.empty()) return p;
    return read_png(bytes, PngAs::Rgb, 1, [&out](int w, int h, int) {
        out = ColorImage(w, h);
        return out.pixels.data();
    });
}

std::string encode_png_gray(ConstByteView plane, std::vector<std::uint8_t>& out, bool fast) {
    return png_to_memory(plane.width, plane.height, PNG_COLOR_TYPE_GRAY, 8, plane.data, plane.stride, fast, out);
}

std::string encode_png_rgb(const ColorImage& image, std::vector<std::uint8_t>& out, bool fast) {
    return png_to_memory(image.width, image.height, PNG_COLOR_TYPE_RGB, 8, image.pixels.data(),
                         static_cast<std::ptrdiff_t>(image.width) * 3, fast, out);
}

std::string save_gray_png(const std::string& path, ConstByteView plane) {
    std::vector<std::uint8_t> bytes;
    if (auto e = encode_png_gray(plane, bytes, false); !e.empty()) return path + ": " + e;
    return write_file(path, bytes);
}

std::string save_gray16_png(const std::string& path, PlaneView<const std::uint16_t> plane) {
    std::vector<std::uint8_t> bytes;
    if (auto e = png_to_memory(plane.width, plane.height, PNG_COLOR_TYPE_GRAY, 16,
                               reinterpret_cast<const std::uint8_t*>(plane.data),
                               static_cast<std::ptrdiff_t>(plane.stride) * 2, false, bytes);
        !e.empty())
        return path + ": " + e;
    return write_file(path, bytes);
}

std::string save_color_png(const std::string& path, const ColorImage& image) {
    std::vector<std::uint8_t> bytes;
    if (auto e = encode_png_rgb(image, bytes, false); !e.empty()) return path + ": " + e;
    return write_file(path, bytes);
}

} // namespace rfcam
