// SPDX-License-Identifier: MIT
// Image views (pointer, size, stride) and small owning planes for the pipeline.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace rfcam {

/// Order of the three bytes of a packed 8-bit color pixel.
enum class ChannelOrder : std::uint8_t { RGB, BGR };

/// A read-only view of a packed 8-bit, 3-channel image. `stride` is in bytes
/// between the starts of consecutive rows. The view never owns the pixels.
struct ColorView {
    const std::uint8_t* data = nullptr;
    int width = 0;
    int height = 0;
    std::ptrdiff_t stride = 0;
    ChannelOrder order = ChannelOrder::RGB;

    [[nodiscard]] bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
    [[nodiscard]] const std::uint8_t* row(int y) const { return data + y * stride; }
    /// Red, green and blue of pixel (x, y), whatever the channel order.
    void rgb(int x, int y, std::uint8_t& r, std::uint8_t& g, std::uint8_t& b) const {
        const std::uint8_t* p = row(y) + 3 * x;
        if (order == ChannelOrder::RGB) {
            r = p[0], g = p[1], b = p[2];
        } else {
            b = p[0], g = p[1], r = p[2];
        }
    }
};

/// A view of a single-channel plane of T. `stride` is in elements of T.
template <class T> struct PlaneView {
    T* data = nullptr;
    int width = 0;
    int height = 0;
    std::ptrdiff_t stride = 0;

    [[nodiscard]] bool empty() const { return data == nullptr || width <= 0 || height <= 0; }
    [[nodiscard]] T* row(int y) const { return data + y * stride; }
    [[nodiscard]] T& at(int x, int y) const { return data[y * stride + x]; }
    [[nodiscard]] bool contains(int x, int y) const {
        return x >= 0 && y >= 0 && x < width && y < height;
    }
    operator PlaneView<const T>() const { return {data, width, height, stride}; }
};

using FloatView = PlaneView<float>;
using ConstFloatView = PlaneView<const float>;
using ByteView = PlaneView<std::uint8_t>;
using ConstByteView = PlaneView<const std::uint8_t>;

/// An owning, tightly packed plane. Resizing to the same size keeps the
/// buffer, so a plane sized once allocates nothing per frame.
template <class T> class Plane {
public:
    Plane() = default;
    Plane(int width, int height, T fill = T{}) { resize(width, height, fill); }

    void resize(int width, int height, T fill = T{}) {
        width_ = width;
        height_ = height;
        pixels_.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height), fill);
    }
    void fill(T value) { std::fill(pixels_.begin(), pixels_.end(), value); }

    [[nodiscard]] int width() const { return width_; }
    [[nodiscard]] int height() const { return height_; }
    [[nodiscard]] T* data() { return pixels_.data(); }
    [[nodiscard]] const T* data() const { return pixels_.data(); }
    [[nodiscard]] bool contains(int x, int y) const {
        return x >= 0 && y >= 0 && x < width_ && y < height_;
    }
    [[nodiscard]] T& at(int x, int y) { return pixels_[index(x, y)]; }
    [[nodiscard]] const T& at(int x, int y) const { return pixels_[index(x, y)]; }

    [[nodiscard]] PlaneView<T> view() { return {pixels_.data(), width_, height_, width_}; }
    [[nodiscard]] PlaneView<const T> view() const { return {pixels_.data(), width_, height_, width_}; }

private:
    [[nodiscard]] std::size_t index(int x, int y) const {
        return static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) +
               static_cast<std::size_t>(x);
    }
    int width_ = 0;
    int height_ = 0;
    std::vector<T> pixels_;
};

/// An owning packed 8-bit RGB image (for tests, the rig and the CLI).
struct ColorImage {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> pixels; // RGB, row-major, stride 3 * width

    ColorImage() = default;
    ColorImage(int w, int h) : width(w), height(h), pixels(static_cast<std::size_t>(w) * h * 3) {}
    [[nodiscard]] std::uint8_t* at(int x, int y) {
        return pixels.data() + (static_cast<std::size_t>(y) * width + x) * 3;
    }
    [[nodiscard]] ColorView view() const {
        return {pixels.data(), width, height, static_cast<std::ptrdiff_t>(width) * 3,
                ChannelOrder::RGB};
    }
};

} // namespace rfcam
