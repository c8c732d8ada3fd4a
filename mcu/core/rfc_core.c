// SPDX-License-Identifier: MIT
// Portable firmware core: command handling, frame state machine, safety, event stream. No registers.
#include "rfc_core.h"

#include "rfc_hal.h"

#include <string.h>

// ---------------------------------------------------------------------------------------------
// Events (timing context, or main context with interrupts masked)

static void push_event(rfc_core* c, const rfc_event* e) {
    // The sequence number is taken even when the queue is full, so a dropped event shows up as
    // a gap in the host's view of the stream instead of disappearing silently.
    uint8_t seq = c->ev_seq++;
    uint8_t head = c->evq_head;
    uint8_t next = (uint8_t)((head + 1u) % RFC_EVQ_LEN);
    if (next == c->evq_tail) {
        c->events_dropped++;
        return;
    }
    c->evq[head] = *e;
    c->evq[head].seq = seq;
    c->evq_head = next;
}

static void report_flash(rfc_core* c, uint8_t extra_flags, uint32_t lit_ticks) {
    rfc_event e;
    memset(&e, 0, sizeof e);
    e.type = RFC_EVT_FLASH;
    e.frame_counter = c->cur.counter;
    e.slot = c->cur.slot;
    e.flags = (uint8_t)(c->cur.flags | extra_flags);
    e.at_ticks = c->cur.exposure_start_ticks;
    e.offset_ticks = (uint32_t)(c->cur.flash_start_ticks - c->cur.exposure_start_ticks);
    e.lit_ticks = lit_ticks;
    e.late_ticks = c->cur.late_ticks;
    push_event(c, &e);
    c->flash_active = false;
}

// Frames first..first+count-1 ran without trigger or light and get no FLASH event of their own.
static void report_unreported(rfc_core* c, uint32_t first, uint32_t count, uint64_t first_ticks) {
    rfc_event e;
    memset(&e, 0, sizeof e);
    e.type = RFC_EVT_UNREPORTED;
    e.frame_counter = first;
    e.detail = count;
    e.at_ticks = first_ticks;
    push_event(c, &e);
}

// ---------------------------------------------------------------------------------------------
// Outputs

static void outputs_all_off(rfc_core* c) {
    rfc_hal_outputs(c->hal_user, 0, RFC_CHANNEL_MASK);
    rfc_hal_trigger(c->hal_user, false);
    c->lit_mask = 0;
    c->trigger_on = false;
}

// Ends whatever is running; the flash in progress, if any, is reported as clipped.
static void stop_outputs(rfc_core* c, uint64_t now_ticks) {
    if (c->flash_active) {
        uint64_t lit = now_ticks > c->cur.flash_start_ticks ? now_ticks - c->cur.flash_start_ticks
                                                            : 0;
        report_flash(c, RFC_FLASH_CLIPPED, (uint32_t)(lit < c->window_ticks ? lit : c->window_ticks));
    }
    outputs_all_off(c);
    c->nsteps = c->istep = 0;
    c->frame_pending = false;
    c->trigger_mode = RFC_TRIG_IDLE;
}

static void enter_fault(rfc_core* c, uint8_t code, uint32_t detail, uint64_t now_ticks) {
    stop_outputs(c, now_ticks);
    c->fault = code;
    rfc_event e;
    memset(&e, 0, sizeof e);
    e.type = RFC_EVT_FAULT;
    e.code = code;
    e.flags = 1; // leds_off: the outputs were switched off before this event was queued
    e.at_ticks = now_ticks;
    e.detail = detail;
    push_event(c, &e);
}

// ---------------------------------------------------------------------------------------------
// Frame state machine (timing context)

uint64_t rfc_core_us_to_ticks(const rfc_core* c, uint64_t us) {
    return us * c->board.tick_hz / 1000000u;
}

static void advance_frame(rfc_core* c) {
    if (c->trigger_mode == RFC_TRIG_CONTINUOUS) {
        c->next_frame_ticks += c->pwm_ticks;
        return;
    }
    // Fractional accumulator: the frame grid stays exact over hours without 64-bit division.
    c->next_frame_ticks += c->period_ticks;
    c->period_frac += c->period_rem;
    if (c->period_frac >= 1000000u) {
        c->period_frac -= 1000000u;
        c->next_frame_ticks += 1;
    }
}

static uint8_t choose_slot(rfc_core* c) {
    switch (c->select_mode) {
    case RFC_SEL_GPIO:
        return rfc_hal_pattern_select(c->hal_user) ? 1u : 0u;
    case RFC_SEL_COMMAND:
        return c->cmd_slot;
    default: {
        uint8_t s = c->alt_next;
        c->alt_next ^= 1u;
        return s;
    }
    }
}

static void add_step(rfc_core* c, uint64_t at, uint32_t set, uint32_t clear, uint8_t what) {
    if (c->nsteps > 0) {
        rfc_step* last = &c->steps[c->nsteps - 1];
        if (last->at_ticks == at) {
            // Same instant: one step. Clears after sets cannot happen at one time in a timeline
            // (edges are distinct), so OR-ing the masks keeps the meaning.
            last->set_mask |= set;
            last->clear_mask |= clear;
            last->what |= what;
            return;
        }
    }
    c->steps[c->nsteps++] = (rfc_step){at, set, clear, what};
}

static void skipped_frame(rfc_core* c, uint64_t t0, uint8_t flags) {
    c->cur.counter = c->frame_counter++;
    c->cur.slot = choose_slot(c);
    c->cur.flags = (uint8_t)(flags | RFC_FLASH_SKIPPED);
    c->cur.exposure_start_ticks = t0;
    c->cur.flash_start_ticks = t0;
    c->cur.late_ticks = 0;
    report_flash(c, 0, 0);
}

// Starts the frame whose exposure began (follower) or is due (master) at t0_ticks.
static void frame_start(rfc_core* c, uint64_t t0, uint64_t now, bool follower) {
    if (c->flash_active) {
        // The previous flash is still running (follower: the next strobe came early).
        uint64_t lit = now - c->cur.flash_start_ticks;
        rfc_hal_outputs(c->hal_user, 0, RFC_CHANNEL_MASK);
        c->lit_mask = 0;
        report_flash(c, RFC_FLASH_CLIPPED, (uint32_t)(lit < c->window_ticks ? lit : c->window_ticks));
    }
    c->nsteps = c->istep = 0;

    if (c->trigger_mode == RFC_TRIG_CONTINUOUS) {
        uint8_t slot = c->cmd_slot;
        const rfc_timeline* tl = &c->tl[slot][c->tl_active[slot]];
        for (unsigned i = 0; i < tl->count; ++i)
            add_step(c, t0 + tl->edge[i].at_ticks, tl->edge[i].set_mask, tl->edge[i].clear_mask, 0);
        return;
    }

    uint64_t late = now > t0 ? now - t0 : 0;
    uint8_t flags = follower ? RFC_FLASH_FOLLOWER : 0;
    // A late start moves the whole frame to now rather than firing past edges in a burst: in
    // master mode the trigger moves with it, so the flash still sits inside the exposure.
    uint64_t base = t0;
    if (late > c->late_tol_ticks) {
        flags |= RFC_FLASH_LATE;
        base = now;
    }
    c->cur.counter = c->frame_counter++;
    c->cur.slot = choose_slot(c);
    c->cur.flags = flags;
    c->cur.exposure_start_ticks = follower ? t0 : base;
    c->cur.flash_start_ticks = base + c->delay_ticks;
    c->cur.late_ticks = (uint32_t)(late > 0xFFFFFFFFu ? 0xFFFFFFFFu : late);

    // Follower: the flash must end inside the sensor's exposure. Master: a frame moved this
    // late must still release its trigger before the next frame's slot.
    bool fits = follower ? (base - t0) + c->delay_ticks + c->window_ticks <= c->exposure_ticks
                         : base + c->exposure_ticks < c->next_frame_ticks;
    if (!(c->patterns_valid & (1u << c->cur.slot)) || !fits) {
        c->cur.flags |= RFC_FLASH_SKIPPED;
        report_flash(c, 0, 0);
        if (!follower && fits) { // keep one trigger per reported frame
            add_step(c, base, 0, 0, RFC_STEP_TRIGGER_ON);
            add_step(c, base + c->exposure_ticks, 0, 0, RFC_STEP_TRIGGER_OFF);
        }
        return;
    }

    if (!follower) add_step(c, base, 0, 0, RFC_STEP_TRIGGER_ON);
    const rfc_timeline* tl = &c->tl[c->cur.slot][c->tl_active[c->cur.slot]];
    uint64_t fs = c->cur.flash_start_ticks;
    for (unsigned i = 0; i < tl->count; ++i) {
        uint8_t what = RFC_STEP_FLASH_EDGE;
        if (i + 1u == tl->count) what |= RFC_STEP_FLASH_END;
        add_step(c, fs + tl->edge[i].at_ticks, tl->edge[i].set_mask, tl->edge[i].clear_mask, what);
    }
    if (!follower) add_step(c, base + c->exposure_ticks, 0, 0, RFC_STEP_TRIGGER_OFF);
    c->flash_active = true;
}

static void exec_step(rfc_core* c, const rfc_step* s, uint64_t now) {
    if (s->set_mask | s->clear_mask) {
        rfc_hal_outputs(c->hal_user, s->set_mask, s->clear_mask);
        c->lit_mask = (c->lit_mask | s->set_mask) & ~s->clear_mask;
    }
    if (s->what & RFC_STEP_TRIGGER_ON) {
        rfc_hal_trigger(c->hal_user, true);
        c->trigger_on = true;
    }
    if (s->what & RFC_STEP_TRIGGER_OFF) {
        rfc_hal_trigger(c->hal_user, false);
        c->trigger_on = false;
    }
    if ((s->what & RFC_STEP_FLASH_EDGE) && now - s->at_ticks > c->late_tol_ticks)
        c->cur.flags |= RFC_FLASH_LATE;
    if (s->what & RFC_STEP_FLASH_END) report_flash(c, 0, c->window_ticks);
}

static void master_frame_due(rfc_core* c, uint64_t now) {
    uint64_t t0 = c->next_frame_ticks;
    advance_frame(c);
    if (c->trigger_mode == RFC_TRIG_MASTER) {
        // Whole frames missed (a stall): no trigger, no light. The first RFC_MAX_SKIP_EVENTS are
        // reported one by one as skipped; the rest of a long stall as one UNREPORTED range, so
        // every frame counter is accounted for with a bounded number of events.
        unsigned reported = 0;
        uint32_t unreported = 0, first_unreported = 0;
        uint64_t first_unreported_ticks = 0;
        while (c->next_frame_ticks <= now) {
            if (reported < RFC_MAX_SKIP_EVENTS) {
                skipped_frame(c, t0, RFC_FLASH_LATE);
                ++reported;
            } else {
                if (unreported++ == 0) {
                    first_unreported = c->frame_counter;
                    first_unreported_ticks = t0;
                }
                c->frame_counter++;
                if (c->select_mode == RFC_SEL_ALTERNATE) c->alt_next ^= 1u;
            }
            t0 = c->next_frame_ticks;
            advance_frame(c);
        }
        if (unreported) report_unreported(c, first_unreported, unreported, first_unreported_ticks);
    } else {
        while (c->next_frame_ticks <= now) {
            t0 = c->next_frame_ticks;
            advance_frame(c);
        }
    }
    frame_start(c, t0, now, false);
}

uint64_t rfc_core_next_deadline(const rfc_core* c) {
    uint64_t d = UINT64_MAX;
    if (c->istep < c->nsteps) d = c->steps[c->istep].at_ticks;
    if (c->frame_pending && c->next_frame_ticks < d) d = c->next_frame_ticks;
    if (c->trigger_mode != RFC_TRIG_IDLE) {
        uint64_t s = c->last_rx_ticks + c->host_timeout_ticks + 1u;
        if (s < d) d = s;
    }
    return d;
}

void rfc_core_run_due(rfc_core* c, uint64_t now) {
    if (c->trigger_mode != RFC_TRIG_IDLE && now > c->last_rx_ticks &&
        now - c->last_rx_ticks > c->host_timeout_ticks) {
        enter_fault(c, RFC_FAULT_HOST_SILENT, c->host_timeout_ms, now);
        return;
    }
    for (;;) {
        bool step_due = c->istep < c->nsteps && c->steps[c->istep].at_ticks <= now;
        bool frame_due = c->frame_pending && c->next_frame_ticks <= now;
        if (!step_due && !frame_due) break;
        if (step_due && (!frame_due || c->steps[c->istep].at_ticks <= c->next_frame_ticks)) {
            rfc_step s = c->steps[c->istep++];
            if (c->istep == c->nsteps) c->istep = c->nsteps = 0;
            exec_step(c, &s, now);
        } else {
            master_frame_due(c, now);
        }
    }
}

void rfc_core_on_strobe(rfc_core* c, uint64_t edge_ticks, uint64_t now_ticks) {
    if (c->trigger_mode != RFC_TRIG_FOLLOWER) return;
    frame_start(c, edge_ticks, now_ticks, true);
    rfc_core_run_due(c, now_ticks);
}

// ---------------------------------------------------------------------------------------------
// Main context: configuration

static void rebuild_timeline(rfc_core* c, unsigned slot, bool swap) {
    bool continuous = c->tl_continuous;
    uint32_t window = continuous ? c->pwm_ticks : c->window_ticks;
    uint8_t target = swap ? (uint8_t)(c->tl_active[slot] ^ 1u) : c->tl_active[slot];
    rfc_timeline_build(&c->tl[slot][target], &c->pattern[slot], window ? window : 1u, continuous);
    // Single-byte store: the timing context reads the index once per frame start and never
    // runs concurrently with it on one core, so it sees the old or the new table, whole.
    c->tl_active[slot] = target;
}

static void tx_put(rfc_core* c, const uint8_t* data, size_t n) {
    size_t used = (size_t)((c->tx_head + RFC_TX_BUF - c->tx_tail) % RFC_TX_BUF);
    if (n > RFC_TX_BUF - 1u - used) {
        c->tx_overflows++;
        return;
    }
    for (size_t i = 0; i < n; ++i) {
        c->tx[c->tx_head] = data[i];
        c->tx_head = (uint16_t)((c->tx_head + 1u) % RFC_TX_BUF);
    }
}

static size_t tx_free(const rfc_core* c) {
    size_t used = (size_t)((c->tx_head + RFC_TX_BUF - c->tx_tail) % RFC_TX_BUF);
    return RFC_TX_BUF - 1u - used;
}

size_t rfc_core_tx_pending(const rfc_core* c) {
    return (size_t)((c->tx_head + RFC_TX_BUF - c->tx_tail) % RFC_TX_BUF);
}

size_t rfc_core_tx_take(rfc_core* c, uint8_t* out, size_t max) {
    size_t n = 0;
    while (n < max && c->tx_tail != c->tx_head) {
        out[n++] = c->tx[c->tx_tail];
        c->tx_tail = (uint16_t)((c->tx_tail + 1u) % RFC_TX_BUF);
    }
    return n;
}

static void reply(rfc_core* c, uint8_t type, uint8_t seq, const uint8_t* payload, size_t len) {
    c->last_reply_len =
        (uint8_t)rfc_frame_encode(type, seq, payload, len, c->last_reply, sizeof c->last_reply);
    tx_put(c, c->last_reply, c->last_reply_len);
}

// Returns the status so handlers can end with `return ack(...)`.
static int ack(rfc_core* c, const rfc_frame* f, uint8_t status, uint16_t detail) {
    uint8_t p[RFC_ACK_LEN];
    p[0] = status;
    p[1] = f->type;
    rfc_put_u16(p + 2, detail);
    reply(c, RFC_MSG_ACK, f->seq, p, sizeof p);
    return status;
}

static void put_name(uint8_t* p, const char* name) {
    memset(p, 0, RFC_BOARD_NAME_LEN);
    for (unsigned i = 0; name && name[i] && i < RFC_BOARD_NAME_LEN; ++i) p[i] = (uint8_t)name[i];
}

static int cmd_identify(rfc_core* c, const rfc_frame* f) {
    uint8_t p[RFC_IDENTIFY_REPLY_LEN];
    rfc_put_u16(p + 0, RFC_PROTO_VERSION);
    rfc_put_u32(p + 2, c->proto_hash);
    p[6] = c->board.fw_major;
    p[7] = c->board.fw_minor;
    p[8] = c->board.fw_patch;
    p[9] = c->board.flags;
    rfc_put_u32(p + 10, c->board.tick_hz);
    p[14] = RFC_CHANNELS;
    p[15] = RFC_PATTERN_SLOTS;
    rfc_put_u16(p + 16, RFC_DUTY_MAX);
    p[18] = c->board.reset_cause;
    put_name(p + 19, c->board.name);
    reply(c, RFC_MSG_IDENTIFY_REPLY, f->seq, p, sizeof p);
    return RFC_OK;
}

static uint16_t sat16(uint32_t v) { return v > 0xFFFFu ? 0xFFFFu : (uint16_t)v; }

static int cmd_status(rfc_core* c, const rfc_frame* f, uint64_t now) {
    uint8_t p[RFC_STATUS_REPLY_LEN];
    p[0] = c->trigger_mode;
    p[1] = c->select_mode;
    p[2] = c->lit_mask != 0;
    p[3] = c->fault;
    rfc_put_u32(p + 4, c->frame_counter);
    rfc_put_u64(p + 8, now);
    rfc_put_u16(p + 16, sat16(c->dec.stats.crc_errors));
    rfc_put_u16(p + 18, sat16(c->dec.stats.cobs_errors + c->dec.stats.length_errors));
    rfc_put_u16(p + 20, sat16(c->dec.stats.overflows + c->rx_overruns));
    rfc_put_u16(p + 22, c->unknown_cmds);
    rfc_put_u16(p + 24, c->duplicates);
    rfc_put_u16(p + 26, c->events_dropped);
    p[28] = c->patterns_valid;
    p[29] = c->board.reset_cause;
    rfc_put_u32(p + 30, c->host_timeout_ms);
    reply(c, RFC_MSG_STATUS_REPLY, f->seq, p, sizeof p);
    return RFC_OK;
}

static bool patterns_ready(const rfc_core* c, uint8_t select_mode, uint8_t slot) {
    if (select_mode == RFC_SEL_COMMAND) return (c->patterns_valid >> slot) & 1u;
    return (c->patterns_valid & 3u) == 3u;
}

static int cmd_set_pattern(rfc_core* c, const rfc_frame* f) {
    if (f->len != RFC_SET_PATTERN_LEN) return ack(c, f, RFC_E_LENGTH, 0);
    uint8_t slot = f->payload[0];
    if (slot >= RFC_PATTERN_SLOTS) return ack(c, f, RFC_E_RANGE, 0);
    rfc_pattern p;
    for (unsigned i = 0; i < RFC_CHANNELS; ++i) p.duty[i] = rfc_get_u16(f->payload + 1 + 2 * i);
    uint16_t detail = 0;
    int st = rfc_pattern_check(&p, &c->limits, &detail);
    if (st != RFC_OK) return ack(c, f, (uint8_t)st, detail); // the old pattern stays in place
    c->pattern[slot] = p;
    rebuild_timeline(c, slot, true);
    c->patterns_valid |= (uint8_t)(1u << slot);
    return ack(c, f, RFC_OK, 0);
}

static int cmd_set_limits(rfc_core* c, const rfc_frame* f, uint64_t now) {
    if (f->len != RFC_SET_LIMITS_LEN) return ack(c, f, RFC_E_LENGTH, 0);
    rfc_limits l = {rfc_get_u16(f->payload), rfc_get_u32(f->payload + 2)};
    uint16_t detail = 0;
    if (rfc_limits_check(&l, &detail) != RFC_OK) return ack(c, f, RFC_E_RANGE, detail);
    c->limits = l;
    uint8_t valid = 0;
    for (unsigned s = 0; s < RFC_PATTERN_SLOTS; ++s)
        if (((c->patterns_valid >> s) & 1u) && rfc_pattern_check(&c->pattern[s], &l, &detail) == 0)
            valid |= (uint8_t)(1u << s);
    uint32_t irq = rfc_hal_irq_save();
    c->patterns_valid = valid;
    if (c->trigger_mode != RFC_TRIG_IDLE && !patterns_ready(c, c->select_mode, c->cmd_slot))
        enter_fault(c, RFC_FAULT_PATTERN_INVALID, valid, now);
    rfc_hal_irq_restore(irq);
    return ack(c, f, RFC_OK, valid);
}

static int cmd_set_timing(rfc_core* c, const rfc_frame* f) {
    if (f->len != RFC_SET_TIMING_LEN) return ack(c, f, RFC_E_LENGTH, 0);
    if (c->trigger_mode != RFC_TRIG_IDLE) return ack(c, f, RFC_E_BUSY, 0);
    rfc_timing_us t = {rfc_get_u32(f->payload), rfc_get_u32(f->payload + 4),
                       rfc_get_u32(f->payload + 8), rfc_get_u32(f->payload + 12),
                       rfc_get_u32(f->payload + 16)};
    if (t.frame_period_us < RFC_FRAME_PERIOD_MIN_US || t.frame_period_us > RFC_FRAME_PERIOD_MAX_US)
        return ack(c, f, RFC_E_RANGE, 0);
    if (t.exposure_us == 0 || t.exposure_us > t.frame_period_us - RFC_FRAME_GAP_MIN_US)
        return ack(c, f, RFC_E_RANGE, 1);
    if (t.flash_delay_us > t.exposure_us) return ack(c, f, RFC_E_RANGE, 2);
    if (t.flash_window_us == 0 || t.flash_window_us > RFC_FLASH_WINDOW_MAX_US ||
        t.flash_window_us > t.exposure_us - t.flash_delay_us)
        return ack(c, f, RFC_E_RANGE, 3);
    if (t.pwm_period_us < RFC_PWM_PERIOD_MIN_US || t.pwm_period_us > RFC_PWM_PERIOD_MAX_US)
        return ack(c, f, RFC_E_RANGE, 4);
    uint64_t period_x = (uint64_t)t.frame_period_us * c->board.tick_hz;
    if (period_x / 1000000u > 0xFFFFFFFFu) return ack(c, f, RFC_E_RANGE, 0);
    c->timing = t;
    c->period_ticks = (uint32_t)(period_x / 1000000u);
    c->period_rem = (uint32_t)(period_x % 1000000u);
    c->exposure_ticks = (uint32_t)rfc_core_us_to_ticks(c, t.exposure_us);
    c->delay_ticks = (uint32_t)rfc_core_us_to_ticks(c, t.flash_delay_us);
    c->window_ticks = (uint32_t)rfc_core_us_to_ticks(c, t.flash_window_us);
    c->pwm_ticks = (uint32_t)rfc_core_us_to_ticks(c, t.pwm_period_us);
    c->timing_set = true;
    for (unsigned s = 0; s < RFC_PATTERN_SLOTS; ++s) rebuild_timeline(c, s, false);
    return ack(c, f, RFC_OK, 0);
}

static int cmd_set_mode(rfc_core* c, const rfc_frame* f, uint64_t now) {
    if (f->len != RFC_SET_MODE_LEN) return ack(c, f, RFC_E_LENGTH, 0);
    uint8_t trig = f->payload[0], sel = f->payload[1], slot = f->payload[2];
    if (trig > RFC_TRIG_CONTINUOUS) return ack(c, f, RFC_E_RANGE, 0);
    if (sel > RFC_SEL_COMMAND) return ack(c, f, RFC_E_RANGE, 1);
    if (slot >= RFC_PATTERN_SLOTS) return ack(c, f, RFC_E_RANGE, 2);
    if (trig != RFC_TRIG_IDLE) {
        if (c->fault) return ack(c, f, RFC_E_FAULT, c->fault);
        if (!c->timing_set) return ack(c, f, RFC_E_STATE, 1);
        // Continuous PWM always shows the command slot.
        uint8_t need_sel = trig == RFC_TRIG_CONTINUOUS ? (uint8_t)RFC_SEL_COMMAND : sel;
        if (!patterns_ready(c, need_sel, slot)) return ack(c, f, RFC_E_STATE, 2);
    }
    uint32_t irq = rfc_hal_irq_save();
    stop_outputs(c, now);
    rfc_hal_irq_restore(irq);
    if (trig == RFC_TRIG_IDLE) return ack(c, f, RFC_OK, 0);

    // Timelines depend on the mode (one-pulse or continuous); the timing context is idle now.
    c->tl_continuous = trig == RFC_TRIG_CONTINUOUS;
    c->select_mode = c->tl_continuous ? (uint8_t)RFC_SEL_COMMAND : sel;
    for (unsigned s = 0; s < RFC_PATTERN_SLOTS; ++s) rebuild_timeline(c, s, false);
    irq = rfc_hal_irq_save();
    c->cmd_slot = slot;
    c->alt_next = slot;
    c->period_frac = 0;
    // First frame a little ahead, so a board that sleeps between deadlines can wake for it.
    uint64_t margin = c->board.tick_hz / 500u; // 2 ms
    c->next_frame_ticks = now + margin;
    c->frame_pending = trig != RFC_TRIG_FOLLOWER;
    c->last_rx_ticks = now;
    c->trigger_mode = trig;
    rfc_hal_irq_restore(irq);
    return ack(c, f, RFC_OK, 0);
}

static int handle(rfc_core* c, const rfc_frame* f, uint64_t now) {
    if (c->have_last && f->seq == c->last_seq && f->type == c->last_type && f->crc == c->last_crc) {
        // A retransmission (our reply was lost): answer again, do not execute twice.
        c->duplicates++;
        tx_put(c, c->last_reply, c->last_reply_len);
        return RFC_OK;
    }
    c->have_last = true;
    c->last_seq = f->seq;
    c->last_type = f->type;
    c->last_crc = f->crc;
    switch (f->type) {
    case RFC_CMD_IDENTIFY:
        if (f->len != 0) return ack(c, f, RFC_E_LENGTH, 0);
        return cmd_identify(c, f);
    case RFC_CMD_PING:
        return ack(c, f, f->len == 0 ? RFC_OK : RFC_E_LENGTH, 0);
    case RFC_CMD_SET_PATTERN:
        return cmd_set_pattern(c, f);
    case RFC_CMD_SET_LIMITS:
        return cmd_set_limits(c, f, now);
    case RFC_CMD_SET_TIMING:
        return cmd_set_timing(c, f);
    case RFC_CMD_SET_MODE:
        return cmd_set_mode(c, f, now);
    case RFC_CMD_SELECT_PATTERN:
        if (f->len != RFC_SELECT_PATTERN_LEN) return ack(c, f, RFC_E_LENGTH, 0);
        if (f->payload[0] >= RFC_PATTERN_SLOTS) return ack(c, f, RFC_E_RANGE, 0);
        if (!((c->patterns_valid >> f->payload[0]) & 1u)) return ack(c, f, RFC_E_STATE, 2);
        c->cmd_slot = f->payload[0];
        return ack(c, f, RFC_OK, 0);
    case RFC_CMD_GET_STATUS:
        if (f->len != 0) return ack(c, f, RFC_E_LENGTH, 0);
        return cmd_status(c, f, now);
    case RFC_CMD_SET_SAFETY: {
        if (f->len != RFC_SET_SAFETY_LEN) return ack(c, f, RFC_E_LENGTH, 0);
        uint32_t ms = rfc_get_u32(f->payload);
        if (ms < RFC_HOST_TIMEOUT_MIN_MS || ms > RFC_HOST_TIMEOUT_MAX_MS)
            return ack(c, f, RFC_E_RANGE, 0);
        uint32_t irq = rfc_hal_irq_save();
        c->host_timeout_ms = ms;
        c->host_timeout_ticks = rfc_core_us_to_ticks(c, (uint64_t)ms * 1000u);
        rfc_hal_irq_restore(irq);
        return ack(c, f, RFC_OK, 0);
    }
    case RFC_CMD_CLEAR_FAULT:
        if (f->len != 0) return ack(c, f, RFC_E_LENGTH, 0); // the fault stays latched
        c->fault = RFC_FAULT_NONE;
        return ack(c, f, RFC_OK, 0);
    case RFC_CMD_STOP: {
        // Stopping is always safe: the outputs stop whatever the payload,
        // and a wrong length is still reported.
        uint32_t irq = rfc_hal_irq_save();
        stop_outputs(c, now);
        rfc_hal_irq_restore(irq);
        return ack(c, f, f->len == 0 ? RFC_OK : RFC_E_LENGTH, 0);
    }
    default:
        c->unknown_cmds++;
        return ack(c, f, RFC_E_UNKNOWN, f->type);
    }
}

// ---------------------------------------------------------------------------------------------
// Main context: link

void rfc_core_init(rfc_core* c, const rfc_board_info* board, void* hal_user, uint64_t now) {
    memset(c, 0, sizeof *c);
    c->hal_user = hal_user;
    c->board = *board;
    outputs_all_off(c); // first thing: whatever the pins did during reset, LEDs are now off
    c->proto_hash = rfc_proto_hash();
    rfc_limits_default(&c->limits);
    rfc_decoder_init(&c->dec);
    c->late_tol_ticks = (uint32_t)rfc_core_us_to_ticks(c, RFC_LATE_TOLERANCE_US);
    c->host_timeout_ms = RFC_HOST_TIMEOUT_DEFAULT_MS;
    c->host_timeout_ticks = rfc_core_us_to_ticks(c, (uint64_t)c->host_timeout_ms * 1000u);
    c->last_rx_ticks = now;
    rfc_event e;
    memset(&e, 0, sizeof e);
    e.type = RFC_EVT_BOOT;
    e.code = board->reset_cause;
    e.at_ticks = now;
    push_event(c, &e);
}

void rfc_core_note_rx_overrun(rfc_core* c, uint32_t bytes) {
    c->rx_overruns = sat16((uint32_t)c->rx_overruns + bytes);
}

void rfc_core_rx(rfc_core* c, const uint8_t* data, size_t len, uint64_t now) {
    rfc_frame f;
    for (size_t i = 0; i < len; ++i) {
        if (!rfc_decoder_feed(&c->dec, data[i], &f)) continue;
        // Any valid frame proves the host is alive, even one we will refuse.
        uint32_t irq = rfc_hal_irq_save();
        c->last_rx_ticks = now;
        rfc_hal_irq_restore(irq);
        (void)handle(c, &f, now);
    }
}

static size_t encode_event(const rfc_core* c, const rfc_event* e, uint8_t* out) {
    uint8_t p[RFC_FLASH_LEN];
    size_t n = 0;
    switch (e->type) {
    case RFC_EVT_BOOT:
        p[0] = e->code;
        rfc_put_u32(p + 1, c->proto_hash);
        p[5] = c->board.fw_major;
        p[6] = c->board.fw_minor;
        p[7] = c->board.fw_patch;
        n = RFC_BOOT_LEN;
        break;
    case RFC_EVT_FLASH:
        rfc_put_u32(p, e->frame_counter);
        p[4] = e->slot;
        p[5] = e->flags;
        rfc_put_u64(p + 6, e->at_ticks);
        rfc_put_u32(p + 14, e->offset_ticks);
        rfc_put_u32(p + 18, e->lit_ticks);
        rfc_put_u32(p + 22, e->late_ticks);
        n = RFC_FLASH_LEN;
        break;
    case RFC_EVT_UNREPORTED:
        rfc_put_u32(p, e->frame_counter);
        rfc_put_u32(p + 4, e->detail);
        rfc_put_u64(p + 8, e->at_ticks);
        n = RFC_UNREPORTED_LEN;
        break;
    default:
        p[0] = e->code;
        p[1] = e->flags;
        rfc_put_u64(p + 2, e->at_ticks);
        rfc_put_u32(p + 10, e->detail);
        n = RFC_FAULT_LEN;
        break;
    }
    return rfc_frame_encode(e->type, e->seq, p, n, out, RFC_WIRE_MAX);
}

void rfc_core_poll(rfc_core* c) {
    while (c->evq_tail != c->evq_head) {
        if (tx_free(c) < RFC_WIRE_MAX) return; // back-pressure: the queue absorbs the burst
        uint8_t buf[RFC_WIRE_MAX];
        size_t n = encode_event(c, &c->evq[c->evq_tail], buf);
        tx_put(c, buf, n);
        c->evq_tail = (uint8_t)((c->evq_tail + 1u) % RFC_EVQ_LEN);
    }
}
