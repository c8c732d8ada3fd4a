// SPDX-License-Identifier: MIT
// Pattern tables and the LED thermal limits every uploaded pattern is checked against.
#include "rfc_pattern.h"

void rfc_limits_default(rfc_limits* l) {
    l->channel_duty_max = RFC_HARD_CHANNEL_DUTY_MAX;
    l->total_duty_max = RFC_HARD_TOTAL_DUTY_MAX;
}

int rfc_limits_check(const rfc_limits* l, uint16_t* detail) {
    if (l->channel_duty_max > RFC_HARD_CHANNEL_DUTY_MAX) {
        *detail = 0;
        return RFC_E_RANGE;
    }
    if (l->total_duty_max > RFC_HARD_TOTAL_DUTY_MAX) {
        *detail = 1;
        return RFC_E_RANGE;
    }
    return RFC_OK;
}

uint32_t rfc_pattern_total(const rfc_pattern* p) {
    uint32_t sum = 0;
    for (unsigned c = 0; c < RFC_CHANNELS; ++c) sum += p->duty[c];
    return sum;
}

int rfc_pattern_check(const rfc_pattern* p, const rfc_limits* l, uint16_t* detail) {
    for (unsigned c = 0; c < RFC_CHANNELS; ++c) {
        // RFC_DUTY_MAX is also a hard ceiling: the timeline math assumes duty <= full scale.
        if (p->duty[c] > l->channel_duty_max || p->duty[c] > RFC_DUTY_MAX) {
            *detail = (uint16_t)c;
            return RFC_E_CHANNEL_LIMIT;
        }
    }
    if (rfc_pattern_total(p) > l->total_duty_max) {
        *detail = 0xFFFF;
        return RFC_E_TOTAL_LIMIT;
    }
    return RFC_OK;
}
