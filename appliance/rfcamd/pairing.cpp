// SPDX-License-Identifier: MIT
// Pairing: verified pattern tags and sliding (M1, M2) pairs.
#include "pairing.hpp"

#include <chrono>
#include <cstdlib>

namespace rfcam::daemon {

namespace {
constexpr std::size_t kMaxReports = 64;
std::uint64_t absdiff(std::uint64_t a, std::uint64_t b) { return a > b ? a - b : b - a; }
} // namespace

std::string_view drop_reason_name(DropReason r) {
    switch (r) {
    case DropReason::SensorGap: return "sensor_gap";
    case DropReason::Untagged: return "untagged";
    case DropReason::Ambiguous: return "ambiguous";
    case DropReason::BadFlash: return "bad_flash";
    case DropReason::CounterMismatch: return "counter_mismatch";
    case DropReason::Overrun: return "overrun";
    case DropReason::Held: return "held"; // console LED test or pattern upload: the light was not the slot's
    default: return "?";
    }
}

void ReportBook::add(const FlashReport& r) {
    {
        std::lock_guard lock(mutex_);
        entries_.push_back({r, false});
        if (entries_.size() > kMaxReports) entries_.pop_front();
        if (r.exposure_start_ns > newest_ns_) newest_ns_ = r.exposure_start_ns;
    }
    cv_.notify_all();
}

ReportBook::Find ReportBook::take(std::uint64_t t_ns, std::uint64_t tolerance_ns, FlashReport& out) {
    std::lock_guard lock(mutex_);
    Entry* hit = nullptr;
    int candidates = 0;
    for (Entry& e : entries_) {
        if (absdiff(e.r.exposure_start_ns, t_ns) > tolerance_ns) continue;
        ++candidates;
        if (!e.used) hit = &e;
    }
    if (candidates == 0) return Find::None;
    // A report already used by another frame, or two reports for one
    // timestamp: the frame cannot be told apart, so it is not tagged.
    if (candidates > 1 || !hit) return Find::Ambiguous;
    hit->used = true;
    out = hit->r;
    return Find::One;
}

void ReportBook::wait_after(std::uint64_t t_ns, int timeout_ms) {
    std::unique_lock lock(mutex_);
    cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] { return newest_ns_ >= t_ns; });
}

void ReportBook::clear() {
    std::lock_guard lock(mutex_);
    entries_.clear();
    newest_ns_ = 0;
}

TagResult FrameTagger::tag(std::uint64_t sequence, std::uint64_t sensor_timestamp_ns, ReportBook& book) {
    TagResult res;
    const std::uint64_t t = static_cast<std::uint64_t>(static_cast<std::int64_t>(sensor_timestamp_ns) - offset_ns_);
    switch (book.take(t, static_cast<std::uint64_t>(tolerance_ns_), res.report)) {
    case ReportBook::Find::None: res.reason = DropReason::Untagged; return res;
    case ReportBook::Find::Ambiguous: res.reason = DropReason::Ambiguous; return res;
    case ReportBook::Find::One: break;
    }
    if (!res.report.full) {
        res.reason = DropReason::BadFlash;
        return res;
    }
    const bool same_boot = have_anchor_ && res.report.mcu_epoch == anchor_epoch_;
    const bool consistent =
        !same_boot || static_cast<std::uint64_t>(res.report.frame_counter - anchor_counter_) == sequence - anchor_sequence_;
    // Re-anchor either way: after a contradiction the next frame is judged
    // against this one, so one bad frame costs at most two.
    have_anchor_ = true;
    anchor_sequence_ = sequence;
    anchor_counter_ = res.report.frame_counter;
    anchor_epoch_ = res.report.mcu_epoch;
    if (!consistent) {
        res.reason = DropReason::CounterMismatch;
        return res;
    }
    res.ok = true;
    return res;
}

std::optional<Pair> SlidingPairer::add(const TaggedFrame& f, int& evicted) {
    const int s = f.report.slot ? 1 : 0;
    if (last_slot_ == s) ++repeats;
    last_slot_ = s;
    evicted = latest_[s] ? latest_[s]->buffer : -1;
    latest_[s] = f;
    const auto& other = latest_[1 - s];
    if (!other) return std::nullopt;
    if (f.timestamp_ns < other->timestamp_ns || f.timestamp_ns - other->timestamp_ns > max_gap_ns_) {
        ++stale;
        return std::nullopt;
    }
    Pair p;
    p.m1 = s == 0 ? f : *other;
    p.m2 = s == 1 ? f : *other;
    p.newest_is_m2 = s == 1;
    return p;
}

std::array<int, 2> SlidingPairer::held() const {
    return {latest_[0] ? latest_[0]->buffer : -1, latest_[1] ? latest_[1]->buffer : -1};
}

} // namespace rfcam::daemon
