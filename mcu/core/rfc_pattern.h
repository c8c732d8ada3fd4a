// SPDX-License-Identifier: MIT
// Pattern tables and the LED thermal limits every uploaded pattern is checked against.
#pragma once

#include "../protocol/rfc_proto.h"

#ifdef __cplusplus
extern "C" {
#endif

// Board ceilings the host may tighten but never loosen (LED and driver thermal budget for a
// flash window up to RFC_FLASH_WINDOW_MAX_US at the worst duty).
#ifndef RFC_HARD_CHANNEL_DUTY_MAX
#define RFC_HARD_CHANNEL_DUTY_MAX RFC_DUTY_MAX
#endif
#ifndef RFC_HARD_TOTAL_DUTY_MAX
#define RFC_HARD_TOTAL_DUTY_MAX (18u * RFC_DUTY_MAX) // 3/4 of all channels fully on
#endif

typedef struct rfc_limits {
    uint16_t channel_duty_max;
    uint32_t total_duty_max;
} rfc_limits;

typedef struct rfc_pattern {
    uint16_t duty[RFC_CHANNELS];
} rfc_pattern;

void rfc_limits_default(rfc_limits* l);
// Checks requested limits against the hard ceilings. RFC_OK or RFC_E_RANGE (detail = field).
int rfc_limits_check(const rfc_limits* l, uint16_t* detail);
// RFC_OK, RFC_E_CHANNEL_LIMIT (detail = channel) or RFC_E_TOTAL_LIMIT (detail = 0xFFFF).
int rfc_pattern_check(const rfc_pattern* p, const rfc_limits* l, uint16_t* detail);
uint32_t rfc_pattern_total(const rfc_pattern* p);

#ifdef __cplusplus
}
#endif
