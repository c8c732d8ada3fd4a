// SPDX-License-Identifier: MIT
// STM32F405 firmware entry: the core's timing context on SysTick/EXTI0, its main context in a loop.
#include "../../core/rfc_core.h"
#include "../../core/rfc_hal.h"
#include "board.h"
#include "stm32f405_regs.h"

static rfc_core core;
static board_clocks clocks;
static uint32_t cycles_per_tick_q16; // SysTick cycles per timebase tick, 16.16 fixed point
static uint32_t spin_ticks;          // wake this early, then spin to the exact tick
static uint32_t budget_ticks;        // longest run of deadlines one interrupt chains
static uint32_t main_slot_ticks;     // after such a run, the main loop's guaranteed turn
static uint32_t housekeeping_ticks;  // longest sleep: safety checks and timebase extension

// The timing interrupt wakes RFC_SPIN_US before a deadline and spins on TIM5 to its exact tick;
// a following deadline within RFC_SPIN_US is chained the same way, one further away is left to
// the next alarm, so the main loop (UART, events, watchdog) runs between any two deadlines
// more than RFC_SPIN_US apart. Deadlines closer than that for more than RFC_ISR_BUDGET_US in a
// row (a pathological pattern) end the chain anyway: the main loop then gets RFC_MAIN_SLOT_US
// and the deadlines inside that slot run up to that much late (below RFC_LATE_TOLERANCE_US).
#ifndef RFC_SPIN_US
#define RFC_SPIN_US 5u
#endif
#ifndef RFC_ISR_BUDGET_US
#define RFC_ISR_BUDGET_US 60u
#endif
#ifndef RFC_MAIN_SLOT_US
#define RFC_MAIN_SLOT_US 10u
#endif

// ---- HAL for the core
void rfc_hal_outputs(void* user, uint32_t set_mask, uint32_t clear_mask) {
    (void)user;
    // One BSRR write per port: all edges of a port at one instant change together.
    GPIO_BSRR(0x40021000u) = (set_mask & 0xFFFFu) | ((clear_mask & 0xFFFFu) << 16);
    GPIO_BSRR(0x40020C00u) = ((set_mask >> 16) & 0xFFu) | (((clear_mask >> 16) & 0xFFu) << 16);
}

void rfc_hal_trigger(void* user, bool asserted) {
    (void)user;
    GPIO_BSRR(0x40020C00u) = asserted ? (1u << (8u + 16u)) : (1u << 8u); // active low
}

bool rfc_hal_pattern_select(void* user) {
    (void)user;
    return (GPIO_IDR(0x40020000u) >> 1) & 1u;
}

uint32_t rfc_hal_irq_save(void) {
    uint32_t primask;
    __asm volatile("mrs %0, primask\n cpsid i" : "=r"(primask)::"memory");
    return primask;
}

void rfc_hal_irq_restore(uint32_t state) { __asm volatile("msr primask, %0" ::"r"(state) : "memory"); }

// ---- Timing context
// Arms SysTick for the next deadline (or the housekeeping tick), spin_ticks early; never
// sooner than min_delay ticks from now.
static void alarm_program(uint64_t now, uint32_t min_delay) {
    uint64_t wake = now + housekeeping_ticks;
    uint64_t d = rfc_core_next_deadline(&core);
    if (d < wake) wake = d;
    uint64_t fire = wake > now + spin_ticks ? wake - spin_ticks : now;
    if (fire < now + min_delay) fire = now + min_delay;
    uint32_t cycles = (uint32_t)(((fire - now) * (uint64_t)cycles_per_tick_q16) >> 16);
    if (cycles < 64u) cycles = 64u; // enough to leave the handler before it fires again
    SYST_CSR = 0;
    // A SysTick that expired while this handler ran (it is periodic, and a run of deadlines
    // can outlast its reload) is pending again: drop it, or the handler would re-enter at once
    // and the main loop would never run.
    SCB_ICSR = SCB_ICSR_PENDSTCLR;
    SYST_RVR = cycles - 1u;
    SYST_CVR = 0;
    SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_TICKINT | SYST_CSR_CLKSOURCE;
}

// Runs every core deadline that falls within the spin window, each at its exact tick, and
// returns as soon as the next one is further away than that.
static void dispatch(void) {
    const uint64_t start = board_now();
    uint64_t now = start;
    uint32_t min_delay = 0;
    for (;;) {
        uint64_t d = rfc_core_next_deadline(&core);
        if (d > now + spin_ticks) break; // far enough: back to the main loop until the alarm
        if (now - start > budget_ticks) {
            min_delay = main_slot_ticks; // chained long enough: the main loop's turn first
            break;
        }
        // Bounded: a timebase that stopped counting must not wedge the timing context.
        for (uint32_t i = 0; i < 100000u && now < d; ++i) now = board_now();
        rfc_core_run_due(&core, now);
        now = board_now();
    }
    rfc_core_run_due(&core, now); // safety check on every housekeeping tick
    // From the time now, not the loop's: catching up after a stall can take a while, and the
    // main loop's slot must start when the handler really ends.
    alarm_program(board_now(), min_delay);
}

void SysTick_Handler(void) { dispatch(); }

void EXTI0_IRQHandler(void) {
    uint64_t edge = board_now();
    EXTI_PR = 1u;
    rfc_core_on_strobe(&core, edge, edge);
    alarm_program(board_now(), 0);
}

void board_alarm_start(void) { alarm_program(board_now(), 0); }

int main(void) {
    board_init(&clocks);
    cycles_per_tick_q16 = (uint32_t)(((uint64_t)clocks.sysclk_hz << 16) / clocks.tick_hz);
    // The same bounds on silicon and under QEMU. Under QEMU without -icount the timer
    // interrupts arrive late by the host's timer slack (tens of us, at times ms), so edges
    // there run late and are reported LATE; with -icount they are on time, as on silicon.
    spin_ticks = (uint32_t)((uint64_t)clocks.tick_hz * RFC_SPIN_US / 1000000u);
    budget_ticks = (uint32_t)((uint64_t)clocks.tick_hz * RFC_ISR_BUDGET_US / 1000000u);
    main_slot_ticks = (uint32_t)((uint64_t)clocks.tick_hz * RFC_MAIN_SLOT_US / 1000000u);
    housekeeping_ticks = clocks.tick_hz / 1000u; // 1 ms

    rfc_board_info info = {
        .name = "stm32f405",
        .tick_hz = clocks.tick_hz,
        .flags = clocks.flags,
        .reset_cause = clocks.reset_cause,
        .fw_major = RFCAM_MCU_FW_MAJOR,
        .fw_minor = RFCAM_MCU_FW_MINOR,
        .fw_patch = RFCAM_MCU_FW_PATCH,
    };
    rfc_core_init(&core, &info, 0, board_now());
    board_alarm_start();

    uint8_t rx[64];
    for (;;) {
        board_watchdog_feed(); // only a running main loop keeps the board alive
        uint32_t overruns = 0;
        size_t n = board_uart_take(rx, sizeof rx, &overruns);
        if (overruns) rfc_core_note_rx_overrun(&core, overruns);
        if (n) rfc_core_rx(&core, rx, n, board_now());
        rfc_core_poll(&core);
        uint8_t b;
        while (rfc_core_tx_pending(&core) && (USART_SR(0x40011000u) & USART_SR_TXE)) {
            rfc_core_tx_take(&core, &b, 1);
            (void)board_uart_try_put(b);
        }
    }
}
