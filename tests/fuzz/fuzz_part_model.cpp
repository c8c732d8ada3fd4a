// SPDX-License-Identifier: MIT
// The part model file reader (`rfcam pick --model FILE`, rfcamd's [picking]
// models): any text either gets one printable line of error starting with the
// file's name, or a model that validates, whose sizes, tilts and symmetries
// are in their documented ranges and whose bounding radius is finite; the same
// text gives the same model again.
#include "fuzz_check.hpp"
#include "picking.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

using rfcam::pose::M3;
using rfcam::pose::PartModel;

namespace {

bool same_m3(const M3& a, const M3& b) { return std::memcmp(a.m, b.m, sizeof a.m) == 0; }

bool same(const PartModel& a, const PartModel& b) {
    if (a.name != b.name || a.prims.size() != b.prims.size() || a.symmetries.size() != b.symmetries.size() ||
        a.tilt_a_deg != b.tilt_a_deg || a.tilt_b_deg != b.tilt_b_deg || !same_m3(a.rest, b.rest))
        return false;
    for (std::size_t i = 0; i < a.prims.size(); ++i) {
        const auto &p = a.prims[i], &q = b.prims[i];
        if (p.kind != q.kind || p.center.x != q.center.x || p.center.y != q.center.y || p.center.z != q.center.z ||
            p.half.x != q.half.x || p.half.y != q.half.y || p.half.z != q.half.z || !same_m3(p.rot, q.rot))
            return false;
    }
    for (std::size_t i = 0; i < a.symmetries.size(); ++i)
        if (!same_m3(a.symmetries[i], b.symmetries[i])) return false;
    return true;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    PartModel a;
    const std::string err = rfcam::picking::parse_model_toml(text, "fuzz.toml", a);
    if (!err.empty()) {
        FUZZ_CHECK_ERROR_LINE(err, "fuzz.toml");
        return 0;
    }
    FUZZ_CHECK(a.validate().empty());
    FUZZ_CHECK(one_printable_line(a.name));
    FUZZ_CHECK(!a.prims.empty());
    FUZZ_CHECK(a.symmetries.size() >= 1 && a.symmetries.size() <= 360);
    FUZZ_CHECK(a.tilt_a_deg >= 0.0 && a.tilt_a_deg <= 60.0 && a.tilt_b_deg >= 0.0 && a.tilt_b_deg <= 60.0);
    const double r = a.radius();
    FUZZ_CHECK(std::isfinite(r) && r > 0.0);
    PartModel b;
    FUZZ_CHECK(rfcam::picking::parse_model_toml(text, "fuzz.toml", b).empty());
    FUZZ_CHECK(same(a, b));
    return 0;
}
