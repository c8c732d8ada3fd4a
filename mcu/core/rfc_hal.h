// SPDX-License-Identifier: MIT
// What the portable core needs from a board: outputs, inputs, critical sections. One HAL per board.
#pragma once

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

// Switches LED channels: bit c of set_mask turns channel c on, of clear_mask off. Called from
// the timing context; must be a few register writes (the board precomputes its pin map).
void rfc_hal_outputs(void* user, uint32_t set_mask, uint32_t clear_mask);
// Drives the sensor trigger line (asserted = exposure running).
void rfc_hal_trigger(void* user, bool asserted);
// Reads the pattern-select input: false selects slot 0, true slot 1.
bool rfc_hal_pattern_select(void* user);
// Masks the timing interrupts; returns the previous state for rfc_hal_irq_restore.
uint32_t rfc_hal_irq_save(void);
void rfc_hal_irq_restore(uint32_t state);

#ifdef __cplusplus
}
#endif
