// SPDX-License-Identifier: MIT
// Pairing: tags are verified by timestamp and counters, never inferred; sliding pairs at the frame rate.
#include "pairing.hpp"

#include <doctest/doctest.h>

using namespace rfcam::daemon;

namespace {
constexpr std::uint64_t kPeriod = 66'666'667;
constexpr std::uint64_t kT0 = 1'000'000'000'000;
FlashReport report(std::uint32_t counter, std::uint8_t slot, std::uint32_t epoch = 0) {
    FlashReport r;
    r.frame_counter = counter;
    r.slot = slot;
    r.exposure_start_ns = kT0 + counter * kPeriod;
    r.mcu_epoch = epoch;
    return r;
}
} // namespace

TEST_CASE("tagger: a frame takes the one report at its timestamp - counters advance together") {
    ReportBook book;
    FrameTagger tagger(2'000'000, 0);
    for (std::uint32_t i = 0; i < 6; ++i) book.add(report(i, static_cast<std::uint8_t>(i % 2)));
    auto t0 = tagger.tag(10, kT0 + 500'000, book);
    REQUIRE(t0.ok);
    CHECK(t0.report.frame_counter == 0);
    // Sensor frame 11 was lost: frame 12 matches counter 2, both advanced by 2.
    auto t2 = tagger.tag(12, kT0 + 2 * kPeriod - 300'000, book);
    REQUIRE(t2.ok);
    CHECK(t2.report.slot == 0);
    // The same report twice: ambiguous, dropped.
    CHECK(tagger.tag(13, kT0 + 2 * kPeriod, book).reason == DropReason::Ambiguous);
    // A timestamp between reports (jitter): untagged.
    CHECK(tagger.tag(14, kT0 + 3 * kPeriod + 10'000'000, book).reason == DropReason::Untagged);
}

TEST_CASE("tagger: counters that disagree with the sequence drop the frame") {
    ReportBook book;
    FrameTagger tagger(2'000'000, 0);
    for (std::uint32_t i = 0; i < 4; ++i) book.add(report(i, static_cast<std::uint8_t>(i % 2)));
    REQUIRE(tagger.tag(0, kT0, book).ok);
    // Sequence says one frame later, the report two: contradicted.
    CHECK(tagger.tag(1, kT0 + 2 * kPeriod, book).reason == DropReason::CounterMismatch);
    CHECK(tagger.tag(2, kT0 + 3 * kPeriod, book).ok); // re-anchored
}

TEST_CASE("tagger: a flash not lit in full is a bad flash - a new MCU boot re-anchors") {
    ReportBook book;
    FrameTagger tagger(2'000'000, 0);
    auto r = report(0, 0);
    r.full = false;
    book.add(r);
    CHECK(tagger.tag(0, kT0, book).reason == DropReason::BadFlash);
    book.add(report(1, 1));
    REQUIRE(tagger.tag(1, kT0 + kPeriod, book).ok);
    auto after_reset = report(0, 0, 1);
    after_reset.exposure_start_ns = kT0 + 5 * kPeriod;
    book.add(after_reset);
    CHECK(tagger.tag(5, kT0 + 5 * kPeriod, book).ok);
}

TEST_CASE("pairer: sliding pairs - stale partners refused - repeats counted") {
    SlidingPairer pairer(kPeriod * 3 / 2);
    auto frame = [&](int buf, std::uint64_t seq, std::uint8_t slot) {
        TaggedFrame f;
        f.buffer = buf;
        f.sequence = seq;
        f.timestamp_ns = kT0 + seq * kPeriod;
        f.report.slot = slot;
        return f;
    };
    int ev = 0;
    CHECK_FALSE(pairer.add(frame(0, 0, 0), ev));
    auto p1 = pairer.add(frame(1, 1, 1), ev);
    REQUIRE(p1);
    CHECK(p1->m1.sequence == 0);
    CHECK(p1->m2.sequence == 1);
    auto p2 = pairer.add(frame(2, 2, 0), ev);
    REQUIRE(p2);
    CHECK(ev == 0); // frame 0's buffer handed back
    CHECK(p2->m1.sequence == 2);
    CHECK(p2->m2.sequence == 1);
    // Frame 3 (M2) lost; frame 4 is M1 again: its M2 partner is 3 periods old.
    CHECK_FALSE(pairer.add(frame(3, 4, 0), ev));
    CHECK(pairer.stale == 1);
    CHECK(pairer.repeats == 1);
    auto p5 = pairer.add(frame(4, 5, 1), ev);
    REQUIRE(p5);
    CHECK(p5->m1.sequence == 4);
}
