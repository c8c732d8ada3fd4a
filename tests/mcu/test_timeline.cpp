// SPDX-License-Identifier: MIT
// Flash timeline tests: on-time per channel, edge order, window limits; pattern limit checks.
#include <core/rfc_timeline.h>
#include <doctest/doctest.h>

#include <cmath>
#include <array>
#include <random>

namespace {

// Plays the edges and returns each channel's lit time inside [0, window).
std::array<uint64_t, RFC_CHANNELS> play(const rfc_timeline& t) {
    std::array<uint64_t, RFC_CHANNELS> on{};
    uint32_t state = 0;
    uint32_t since = 0;
    for (unsigned i = 0; i < t.count; ++i) {
        for (unsigned c = 0; c < RFC_CHANNELS; ++c)
            if (state & (1u << c)) on[c] += t.edge[i].at_ticks - since;
        since = t.edge[i].at_ticks;
        state = (state | t.edge[i].set_mask) & ~t.edge[i].clear_mask;
    }
    for (unsigned c = 0; c < RFC_CHANNELS; ++c)
        if (state & (1u << c)) on[c] += t.window_ticks - since; // continuous: on until the end
    return on;
}

} // namespace

TEST_CASE("one-pulse timeline: on-time equals duty x window within one tick, edges sorted") {
    std::mt19937 rng(3);
    for (int iter = 0; iter < 2000; ++iter) {
        rfc_pattern p{};
        for (auto& d : p.duty) {
            unsigned r = static_cast<uint32_t>(rng()) % 10;
            d = r == 0 ? 0 : r == 1 ? RFC_DUTY_MAX : static_cast<uint16_t>(static_cast<uint32_t>(rng()) % (RFC_DUTY_MAX + 1));
        }
        if (iter % 7 == 0) p.duty[3] = p.duty[5] = p.duty[9]; // equal duties share an edge
        uint32_t window = 1 + static_cast<uint32_t>(rng()) % (iter % 2 ? 2000000u : 5000u);
        rfc_timeline t;
        rfc_timeline_build(&t, &p, window, false);
        REQUIRE(t.count <= RFC_TIMELINE_MAX_EDGES);
        REQUIRE(t.count >= 1);
        for (unsigned i = 0; i < t.count; ++i) {
            CHECK(t.edge[i].at_ticks <= window);
            CHECK((t.edge[i].set_mask | t.edge[i].clear_mask) != 0);
            if (i) CHECK(t.edge[i].at_ticks > t.edge[i - 1].at_ticks);
        }
        CHECK(t.edge[t.count - 1].at_ticks == window);
        CHECK(t.edge[t.count - 1].clear_mask == RFC_CHANNEL_MASK);
        auto on = play(t);
        for (unsigned c = 0; c < RFC_CHANNELS; ++c) {
            double ideal = static_cast<double>(p.duty[c]) * window / RFC_DUTY_MAX;
            CHECK(std::fabs(static_cast<double>(on[c]) - ideal) <= 0.5 + 1e-9);
            CHECK(on[c] == t.on_ticks[c]);
        }
    }
}

TEST_CASE("zero duty never lights, full duty lights the whole window") {
    rfc_pattern p{};
    p.duty[0] = RFC_DUTY_MAX;
    p.duty[1] = 0;
    p.duty[2] = 1;
    rfc_timeline t;
    rfc_timeline_build(&t, &p, 100000, false);
    CHECK(t.edge[0].at_ticks == 0);
    CHECK(t.edge[0].set_mask == ((1u << 0) | (1u << 2)));
    auto on = play(t);
    CHECK(on[0] == 100000);
    CHECK(on[1] == 0);
    CHECK(on[2] == 24); // 100000 / 4095 = 24.4
    rfc_pattern dark{};
    rfc_timeline_build(&t, &dark, 1000, false);
    CHECK(t.count == 1); // only the closing all-off edge
}

TEST_CASE("continuous PWM: full-duty channels stay on, no closing edge") {
    rfc_pattern p{};
    p.duty[4] = RFC_DUTY_MAX;
    p.duty[5] = 2048;
    rfc_timeline t;
    rfc_timeline_build(&t, &p, 4095, true);
    REQUIRE(t.count == 2);
    CHECK(t.edge[1].clear_mask == (1u << 5));
    CHECK(t.edge[1].at_ticks == 2048);
    auto on = play(t);
    CHECK(on[4] == 4095);
    CHECK(on[5] == 2048);
}

TEST_CASE("pattern limits: per channel and total, with the offending channel reported") {
    rfc_limits l;
    rfc_limits_default(&l);
    rfc_pattern p{};
    uint16_t detail = 0;
    CHECK(rfc_pattern_check(&p, &l, &detail) == RFC_OK);
    l.channel_duty_max = 3000;
    p.duty[17] = 3001;
    CHECK(rfc_pattern_check(&p, &l, &detail) == RFC_E_CHANNEL_LIMIT);
    CHECK(detail == 17);
    p.duty[17] = 3000;
    CHECK(rfc_pattern_check(&p, &l, &detail) == RFC_OK);
    l.total_duty_max = 10000;
    for (unsigned c = 0; c < 4; ++c) p.duty[c] = 2000; // 8000 + 3000
    CHECK(rfc_pattern_check(&p, &l, &detail) == RFC_E_TOTAL_LIMIT);
    rfc_limits loose{RFC_DUTY_MAX, RFC_HARD_TOTAL_DUTY_MAX + 1};
    CHECK(rfc_limits_check(&loose, &detail) == RFC_E_RANGE);
    CHECK(detail == 1);
}
