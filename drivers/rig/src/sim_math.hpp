// SPDX-License-Identifier: MIT
// Small vector math and deterministic random numbers for the virtual rig (internal).
#pragma once

#include "rfcam/rig/scene.hpp"

#include <cmath>
#include <cstdint>

namespace rfcam::sim {

inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(Vec3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline Vec3 operator*(double s, Vec3 a) { return a * s; }
inline Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline double norm(Vec3 a) { return std::sqrt(dot(a, a)); }
inline Vec3 normalize(Vec3 a) {
    const double n = norm(a);
    return n > 0.0 ? a * (1.0 / n) : Vec3{0.0, 0.0, 0.0};
}
inline Vec3 mul(Vec3 a, Vec3 b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }

/// Rotation as three columns (the images of the local x, y, z axes).
struct Mat3 {
    Vec3 c0{1, 0, 0}, c1{0, 1, 0}, c2{0, 0, 1};
    [[nodiscard]] Vec3 apply(Vec3 v) const { return c0 * v.x + c1 * v.y + c2 * v.z; }
    /// Transpose times v (the inverse of a rotation).
    [[nodiscard]] Vec3 apply_t(Vec3 v) const { return {dot(c0, v), dot(c1, v), dot(c2, v)}; }
    [[nodiscard]] Mat3 then(const Mat3& outer) const { return {outer.apply(c0), outer.apply(c1), outer.apply(c2)}; }
};

inline Mat3 rot_x(double a) { return {{1, 0, 0}, {0, std::cos(a), std::sin(a)}, {0, -std::sin(a), std::cos(a)}}; }
inline Mat3 rot_y(double a) { return {{std::cos(a), 0, -std::sin(a)}, {0, 1, 0}, {std::sin(a), 0, std::cos(a)}}; }
inline Mat3 rot_z(double a) { return {{std::cos(a), std::sin(a), 0}, {-std::sin(a), std::cos(a), 0}, {0, 0, 1}}; }

/// SplitMix64's finalizer: a strong 64-bit mix, the core of the counter-based
/// noise (hash of seed, pixel, channel) and of the scene generator.
inline std::uint64_t mix64(std::uint64_t z) {
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/// A seeded sequence; identical on every platform (no <random> distributions).
class Rng {
public:
    explicit Rng(std::uint64_t seed) : state_(mix64(seed ^ 0x5DEECE66Dull)) {}
    std::uint64_t next() { return mix64(state_ += 0x9E3779B97F4A7C15ull); }
    double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
    double range(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    int below(int n) { return static_cast<int>(uniform() * n); }
    bool chance(double p) { return uniform() < p; }

private:
    std::uint64_t state_;
};

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

} // namespace rfcam::sim
