// SPDX-License-Identifier: MIT
// Portable firmware core: command handling, frame state machine, safety, event stream. No registers.
#pragma once

#include "../protocol/rfc_frame.h"
#include "rfc_timeline.h"

#ifdef __cplusplus
extern "C" {
#endif

// Validation ranges of SET_TIMING / SET_SAFETY (documented in docs/mcu-protocol.md).
#define RFC_FRAME_PERIOD_MIN_US 1000u
#define RFC_FRAME_PERIOD_MAX_US 10000000u
#define RFC_FRAME_GAP_MIN_US 100u // trigger released at least this long before the next frame
#define RFC_FLASH_WINDOW_MAX_US 20000u
#define RFC_PWM_PERIOD_MIN_US 100u
#define RFC_PWM_PERIOD_MAX_US 100000u
#define RFC_HOST_TIMEOUT_MIN_MS 10u
#define RFC_HOST_TIMEOUT_MAX_MS 60000u
#define RFC_HOST_TIMEOUT_DEFAULT_MS 500u
// Missed frames reported one by one (FLASH, SKIPPED | LATE); the rest of a longer stall is
// reported as one UNREPORTED event naming the range of frame counters.
#define RFC_MAX_SKIP_EVENTS 8u
// A frame start or edge later than this is flagged RFC_FLASH_LATE; a frame start that late
// moves the whole frame (trigger and flash) to the moment it actually ran.
#define RFC_LATE_TOLERANCE_US 20u

#define RFC_MAX_STEPS (RFC_TIMELINE_MAX_EDGES + 2u)
#define RFC_EVQ_LEN 16u
#define RFC_TX_BUF 512u

typedef struct rfc_timing_us {
    uint32_t frame_period_us;
    uint32_t exposure_us;
    uint32_t flash_delay_us;
    uint32_t flash_window_us;
    uint32_t pwm_period_us;
} rfc_timing_us;

typedef struct rfc_board_info {
    const char* name;   // at most RFC_BOARD_NAME_LEN characters are reported
    uint32_t tick_hz;   // rate of the ticks given to rfc_core_* (>= 1 MHz, <= 200 MHz)
    uint8_t flags;      // RFC_BOARD_*
    uint8_t reset_cause; // RFC_RESET_*
    uint8_t fw_major, fw_minor, fw_patch;
} rfc_board_info;

// An event as queued by the timing context; the main context frames it.
typedef struct rfc_event {
    uint8_t type;
    uint8_t seq;
    uint8_t slot;
    uint8_t flags;
    uint8_t code;
    uint32_t frame_counter;
    uint64_t at_ticks;
    uint32_t offset_ticks;
    uint32_t lit_ticks;
    uint32_t late_ticks;
    uint32_t detail;
} rfc_event;

#define RFC_STEP_TRIGGER_ON 0x01u
#define RFC_STEP_TRIGGER_OFF 0x02u
#define RFC_STEP_FLASH_EDGE 0x04u
#define RFC_STEP_FLASH_END 0x08u

// One scheduled instant of the running frame: outputs and trigger changes at an absolute time.
typedef struct rfc_step {
    uint64_t at_ticks;
    uint32_t set_mask;
    uint32_t clear_mask;
    uint8_t what;
} rfc_step;

typedef struct rfc_core {
    void* hal_user;
    rfc_board_info board;
    uint32_t proto_hash;

    // Configuration. Written by the main context only while idle (SET_TIMING answers BUSY
    // otherwise); patterns are double-buffered so they can change while frames run.
    rfc_limits limits;
    rfc_pattern pattern[RFC_PATTERN_SLOTS];
    volatile uint8_t patterns_valid; // bit per slot
    bool timing_set;
    rfc_timing_us timing;
    uint32_t period_ticks, period_rem; // period = period_ticks + period_rem / 1e6
    uint32_t exposure_ticks, delay_ticks, window_ticks, pwm_ticks, late_tol_ticks;
    uint32_t host_timeout_ms;
    uint64_t host_timeout_ticks;
    rfc_timeline tl[RFC_PATTERN_SLOTS][2];
    volatile uint8_t tl_active[RFC_PATTERN_SLOTS];
    bool tl_continuous; // timelines built for continuous PWM rather than one pulse

    // Mode, shared by both contexts.
    volatile uint8_t trigger_mode, select_mode, cmd_slot;
    volatile uint8_t fault; // latched rfc_fault, cleared by CLEAR_FAULT
    volatile uint64_t last_rx_ticks;

    // Timing-context state.
    rfc_step steps[RFC_MAX_STEPS];
    uint8_t nsteps, istep;
    bool frame_pending;
    uint64_t next_frame_ticks;
    uint32_t period_frac;
    uint8_t alt_next;
    uint32_t frame_counter;
    uint32_t lit_mask;
    bool trigger_on;
    bool flash_active;
    struct {
        uint32_t counter;
        uint8_t slot, flags;
        uint64_t exposure_start_ticks;
        uint64_t flash_start_ticks;
        uint32_t late_ticks;
    } cur;

    // Events: single producer (timing context, or main context with interrupts masked).
    rfc_event evq[RFC_EVQ_LEN];
    volatile uint8_t evq_head, evq_tail;
    uint8_t ev_seq;
    uint16_t events_dropped;

    // Link, main context only.
    rfc_decoder dec;
    uint8_t tx[RFC_TX_BUF];
    uint16_t tx_head, tx_tail;
    bool have_last;
    uint8_t last_seq, last_type;
    uint16_t last_crc;
    uint8_t last_reply[RFC_WIRE_MAX];
    uint8_t last_reply_len;
    uint16_t unknown_cmds, duplicates, rx_overruns, tx_overflows;
} rfc_core;

// Boot: all outputs off, trigger released, BOOT event queued. now_ticks: the board's clock.
void rfc_core_init(rfc_core* c, const rfc_board_info* board, void* hal_user, uint64_t now_ticks);

// Main context: bytes received from the host.
void rfc_core_rx(rfc_core* c, const uint8_t* data, size_t len, uint64_t now_ticks);
// Main context: bytes the board lost before the core saw them (UART overrun, ring full).
void rfc_core_note_rx_overrun(rfc_core* c, uint32_t bytes);
// Main context: frames queued events into the TX buffer.
void rfc_core_poll(rfc_core* c);
// Main context: takes up to max bytes to transmit. Returns the count.
size_t rfc_core_tx_take(rfc_core* c, uint8_t* out, size_t max);
size_t rfc_core_tx_pending(const rfc_core* c);

// Timing context: when rfc_core_run_due wants to run next (UINT64_MAX: nothing scheduled).
uint64_t rfc_core_next_deadline(const rfc_core* c);
// Timing context: executes every step, frame start and safety check due at now_ticks.
void rfc_core_run_due(rfc_core* c, uint64_t now_ticks);
// Timing context: the sensor's strobe/VSYNC edge (follower mode), captured at edge_ticks.
void rfc_core_on_strobe(rfc_core* c, uint64_t edge_ticks, uint64_t now_ticks);

// Converts microseconds to ticks of this core's clock (exact rational, rounded down).
uint64_t rfc_core_us_to_ticks(const rfc_core* c, uint64_t us);

#ifdef __cplusplus
}
#endif
