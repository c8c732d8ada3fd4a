// SPDX-License-Identifier: MIT
// Procedural scenes of the virtual rig (internal): ray cast primitives into depth, albedo, normals.
#pragma once

#include "rfcam/rig/scene.hpp"

namespace rfcam::sim {

/// Builds one of the catalog's procedural scenes (not cones/teddy). The
/// request's name and size are already checked.
std::string make_procedural_scene(const SceneRequest& request, Scene& out);

} // namespace rfcam::sim
