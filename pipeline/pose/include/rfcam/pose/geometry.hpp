// SPDX-License-Identifier: MIT
// Small 3-D geometry for pose estimation: vectors, rotations, rigid poses and the pinhole camera.
//
// Axes are the camera's (docs/architecture.md): x right, y down, z forward.
// A pose maps part coordinates to camera coordinates: X_cam = R X_part + t,
// t in millimetres. Roll, pitch and yaw are the angles of R = Rz(yaw) Ry(pitch) Rx(roll).
#pragma once

#include <cmath>

namespace rfcam::pose {

struct V3 {
    double x = 0.0, y = 0.0, z = 0.0;
};
inline V3 operator+(V3 a, V3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator-(V3 a) { return {-a.x, -a.y, -a.z}; }
inline V3 operator*(V3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline double dot(V3 a, V3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline double norm(V3 a) { return std::sqrt(dot(a, a)); }
inline V3 normalized(V3 a) {
    const double n = norm(a);
    return n > 0.0 ? a * (1.0 / n) : a;
}

/// A 3x3 matrix, row-major.
struct M3 {
    double m[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    [[nodiscard]] V3 apply(V3 v) const {
        return {m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z, m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
                m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z};
    }
    [[nodiscard]] V3 apply_t(V3 v) const {
        return {m[0][0] * v.x + m[1][0] * v.y + m[2][0] * v.z, m[0][1] * v.x + m[1][1] * v.y + m[2][1] * v.z,
                m[0][2] * v.x + m[1][2] * v.y + m[2][2] * v.z};
    }
    [[nodiscard]] M3 transposed() const {
        M3 r;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) r.m[i][j] = m[j][i];
        return r;
    }
};
M3 operator*(const M3& a, const M3& b);
M3 rot_x(double rad);
M3 rot_y(double rad);
M3 rot_z(double rad);
/// exp of the rotation vector w (axis times angle in radians).
M3 rot_vec(V3 w);
/// The rotation taking unit vector a onto unit vector b by the shortest arc.
M3 rot_between(V3 a, V3 b);
/// R = Rz(yaw) Ry(pitch) Rx(roll), angles in degrees.
M3 from_rpy_deg(double roll, double pitch, double yaw);
void to_rpy_deg(const M3& r, double& roll, double& pitch, double& yaw);
/// The angle in degrees of the rotation a^T b.
double rotation_angle_deg(const M3& a, const M3& b);
/// Re-orthonormalizes a nearly orthonormal matrix (Gram-Schmidt on its columns).
M3 orthonormalized(const M3& r);

struct Pose {
    M3 R;
    V3 t;
    [[nodiscard]] V3 apply(V3 p) const { return R.apply(p) + t; }
};

/// Pinhole camera: pixel centres at integer coordinates, the ray of pixel
/// (x, y) is ((x - cx) / f, (y - cy) / f, 1).
struct Intrinsics {
    int width = 0, height = 0;
    double f = 0.0, cx = 0.0, cy = 0.0;
    /// The virtual rig's camera of a size (a 58 degree diagonal field of view;
    /// principal point at the image centre): f = 1.1 * diagonal / 1.25.
    static Intrinsics for_size(int width, int height);
    [[nodiscard]] bool valid() const { return width > 0 && height > 0 && f > 0.0; }
    /// Projects a camera point (z > 0) to pixel coordinates.
    void project(V3 p, double& u, double& v) const {
        u = cx + f * p.x / p.z;
        v = cy + f * p.y / p.z;
    }
};

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegPerRad = 180.0 / kPi;

} // namespace rfcam::pose
