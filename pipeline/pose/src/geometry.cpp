// SPDX-License-Identifier: MIT
// Rotations, poses and the pinhole camera of the pose estimator.
#include "rfcam/pose/geometry.hpp"

#include <algorithm>

namespace rfcam::pose {

M3 operator*(const M3& a, const M3& b) {
    M3 r;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) r.m[i][j] = a.m[i][0] * b.m[0][j] + a.m[i][1] * b.m[1][j] + a.m[i][2] * b.m[2][j];
    return r;
}

M3 rot_x(double a) {
    const double c = std::cos(a), s = std::sin(a);
    return {{{1, 0, 0}, {0, c, -s}, {0, s, c}}};
}
M3 rot_y(double a) {
    const double c = std::cos(a), s = std::sin(a);
    return {{{c, 0, s}, {0, 1, 0}, {-s, 0, c}}};
}
M3 rot_z(double a) {
    const double c = std::cos(a), s = std::sin(a);
    return {{{c, -s, 0}, {s, c, 0}, {0, 0, 1}}};
}

M3 rot_vec(V3 w) {
    const double th = norm(w);
    if (th < 1e-12) return M3{};
    const V3 k = w * (1.0 / th);
    const double c = std::cos(th), s = std::sin(th), v = 1.0 - c;
    return {{{c + k.x * k.x * v, k.x * k.y * v - k.z * s, k.x * k.z * v + k.y * s},
             {k.y * k.x * v + k.z * s, c + k.y * k.y * v, k.y * k.z * v - k.x * s},
             {k.z * k.x * v - k.y * s, k.z * k.y * v + k.x * s, c + k.z * k.z * v}}};
}

M3 rot_between(V3 a, V3 b) {
    a = normalized(a), b = normalized(b);
    const V3 ax = cross(a, b);
    const double s = norm(ax), c = dot(a, b);
    if (s < 1e-12) return c > 0 ? M3{} : rot_vec(V3{kPi, 0, 0});
    return rot_vec(ax * (std::atan2(s, c) / s));
}

M3 from_rpy_deg(double roll, double pitch, double yaw) {
    return rot_z(yaw / kDegPerRad) * rot_y(pitch / kDegPerRad) * rot_x(roll / kDegPerRad);
}

void to_rpy_deg(const M3& r, double& roll, double& pitch, double& yaw) {
    pitch = std::asin(std::clamp(-r.m[2][0], -1.0, 1.0));
    if (std::abs(r.m[2][0]) < 0.999999) {
        roll = std::atan2(r.m[2][1], r.m[2][2]);
        yaw = std::atan2(r.m[1][0], r.m[0][0]);
    } else { // gimbal lock: put everything in yaw
        roll = 0.0;
        yaw = std::atan2(-r.m[0][1], r.m[1][1]);
    }
    roll *= kDegPerRad, pitch *= kDegPerRad, yaw *= kDegPerRad;
}

double rotation_angle_deg(const M3& a, const M3& b) {
    const M3 d = a.transposed() * b;
    const double tr = d.m[0][0] + d.m[1][1] + d.m[2][2];
    return std::acos(std::clamp((tr - 1.0) / 2.0, -1.0, 1.0)) * kDegPerRad;
}

M3 orthonormalized(const M3& r) {
    V3 c0{r.m[0][0], r.m[1][0], r.m[2][0]}, c1{r.m[0][1], r.m[1][1], r.m[2][1]};
    c0 = normalized(c0);
    c1 = normalized(c1 - c0 * dot(c0, c1));
    const V3 c2 = cross(c0, c1);
    return {{{c0.x, c1.x, c2.x}, {c0.y, c1.y, c2.y}, {c0.z, c1.z, c2.z}}};
}

Intrinsics Intrinsics::for_size(int width, int height) {
    Intrinsics c;
    c.width = width;
    c.height = height;
    c.f = 1.1 * std::sqrt(double(width) * width + double(height) * height) / 1.25;
    c.cx = (width - 1) / 2.0;
    c.cy = (height - 1) / 2.0;
    return c;
}

} // namespace rfcam::pose
