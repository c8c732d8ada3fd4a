// SPDX-License-Identifier: MIT
// Flash timeline: the sorted on/off edges of the 24 channels inside one flash window or PWM period.
#pragma once

#include "rfc_pattern.h"

#include <stdbool.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RFC_CHANNEL_MASK ((1u << RFC_CHANNELS) - 1u)
// One "all on" edge, at most one edge per distinct off time, and a final "all off".
#define RFC_TIMELINE_MAX_EDGES (RFC_CHANNELS + 2u)

typedef struct rfc_edge {
    uint32_t at_ticks; // from the window start
    uint32_t set_mask;
    uint32_t clear_mask;
} rfc_edge;

typedef struct rfc_timeline {
    uint32_t window_ticks;
    uint8_t count;
    bool continuous;
    uint32_t on_ticks[RFC_CHANNELS]; // what the edges below realize, kept for reports and tests
    rfc_edge edge[RFC_TIMELINE_MAX_EDGES];
} rfc_timeline;

// On-time of one channel: duty / RFC_DUTY_MAX of the window, rounded to the nearest tick.
uint32_t rfc_on_ticks(uint16_t duty, uint32_t window_ticks);

// Builds the edges for pattern p in a window of window_ticks (> 0).
// One-pulse (continuous = false): every lit channel turns on at 0 and off after its on-time,
// and an edge at window_ticks turns all channels off, so nothing can stay lit past the window.
// Continuous PWM (continuous = true): the same edges repeat every window; a channel at full
// duty is never cleared (it stays on), and there is no closing edge.
// Edges are sorted by time, at distinct times, each with a non-empty mask.
void rfc_timeline_build(rfc_timeline* t, const rfc_pattern* p, uint32_t window_ticks,
                        bool continuous);

#ifdef __cplusplus
}
#endif
