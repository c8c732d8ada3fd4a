// SPDX-License-Identifier: MIT
// Flash timeline: the sorted on/off edges of the 24 channels inside one flash window or PWM period.
#include "rfc_timeline.h"

uint32_t rfc_on_ticks(uint16_t duty, uint32_t window_ticks) {
    if (duty >= RFC_DUTY_MAX) return window_ticks;
    return (uint32_t)(((uint64_t)duty * window_ticks + RFC_DUTY_MAX / 2u) / RFC_DUTY_MAX);
}

void rfc_timeline_build(rfc_timeline* t, const rfc_pattern* p, uint32_t window_ticks,
                        bool continuous) {
    t->window_ticks = window_ticks;
    t->continuous = continuous;
    t->count = 0;

    // Channels ordered by on-time (insertion sort: 24 items, no recursion, no allocation).
    uint8_t order[RFC_CHANNELS];
    uint32_t lit = 0;
    unsigned n = 0;
    for (unsigned c = 0; c < RFC_CHANNELS; ++c) {
        uint32_t on = rfc_on_ticks(p->duty[c], window_ticks);
        t->on_ticks[c] = on;
        if (on == 0) continue;
        lit |= 1u << c;
        unsigned k = n++;
        while (k > 0 && t->on_ticks[order[k - 1]] > on) {
            order[k] = order[k - 1];
            --k;
        }
        order[k] = (uint8_t)c;
    }
    if (lit) {
        t->edge[0] = (rfc_edge){0, lit, 0};
        t->count = 1;
    }
    for (unsigned i = 0; i < n; ++i) {
        uint32_t on = t->on_ticks[order[i]];
        if (on >= window_ticks) break; // full-duty channels: closed by the window end, or never
        rfc_edge* last = &t->edge[t->count - 1];
        if (last->at_ticks == on && last->set_mask == 0) {
            last->clear_mask |= 1u << order[i];
        } else {
            t->edge[t->count++] = (rfc_edge){on, 0, 1u << order[i]};
        }
    }
    if (!continuous) {
        // Closing edge for everything: the on/off bookkeeping can never leave a channel lit.
        rfc_edge* last = t->count ? &t->edge[t->count - 1] : 0;
        if (last && last->at_ticks == window_ticks && last->set_mask == 0)
            last->clear_mask = RFC_CHANNEL_MASK;
        else
            t->edge[t->count++] = (rfc_edge){window_ticks, 0, RFC_CHANNEL_MASK};
    }
}
