// SPDX-License-Identifier: MIT
// STM32F405 board support: clocks, pins, host UART, timebase, alarm, watchdog.
#pragma once

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

typedef struct board_clocks {
    uint32_t sysclk_hz; // SysTick counts at this rate
    uint32_t tick_hz;   // TIM5, the timebase of every mcu_ticks value
    uint32_t pclk2_hz;  // USART1
    uint8_t flags;      // RFC_BOARD_*
    uint8_t reset_cause;
} board_clocks;

// Clocks, LED outputs low, trigger released, inputs, UART, timebase, watchdog.
void board_init(board_clocks* out);
// Timebase: TIM5 extended to 64 bits. Must be called at least once per 2^32 ticks (the alarm
// wakes every millisecond, which is why that bound is never at risk).
uint64_t board_now(void);
// Drives every LED pin low with no other state needed: safe from fault handlers.
void board_leds_off_now(void);
void board_watchdog_feed(void);
// Host UART: bytes received by the interrupt, and a non-blocking transmit of one byte.
size_t board_uart_take(uint8_t* out, size_t max, uint32_t* overruns);
bool board_uart_try_put(uint8_t byte);
// Arms the timing interrupt for the core's next deadline (or the housekeeping tick).
void board_alarm_start(void);
