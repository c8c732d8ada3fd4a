// SPDX-License-Identifier: MIT
// STM32F405 startup: vector table, reset handler (data/bss init, FPU on), fault handlers LEDs-off.
#include "board.h"
#include "stm32f405_regs.h"

#include <stdint.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);

void Reset_Handler(void);
void Default_Handler(void);
void SysTick_Handler(void);
void USART1_IRQHandler(void);
void EXTI0_IRQHandler(void);

// Anything unexpected, hard faults included: LEDs off first, then wait for the watchdog.
void Default_Handler(void) {
    board_leds_off_now();
    for (;;) {
    }
}

void Reset_Handler(void) {
    // The LED pins are inputs (high impedance) out of reset and the board's pull-downs keep
    // the drivers off; board_init configures them as outputs driven low before anything else.
    uint32_t* src = &_sidata;
    for (uint32_t* dst = &_sdata; dst < &_edata;) *dst++ = *src++;
    for (uint32_t* dst = &_sbss; dst < &_ebss;) *dst++ = 0;
    SCB_CPACR |= 0xFu << 20; // CP10/CP11: -mfloat-abi=hard code may touch the FPU
    __asm volatile("dsb\n isb" ::: "memory");
    main();
    Default_Handler();
}

typedef void (*vector_fn)(void);

// 82 device interrupts (RM0090 table 61); only EXTI0 (6) and USART1 (37) are used.
#define D1 Default_Handler
#define D2 D1, D1
#define D4 D2, D2
#define D8 D4, D4
#define D16 D8, D8
#define D32 D16, D16

__attribute__((section(".isr_vector"), used)) static const vector_fn vectors[16 + 82] = {
    (vector_fn)(uintptr_t)&_estack,
    Reset_Handler,
    Default_Handler, // NMI
    Default_Handler, // HardFault
    Default_Handler, // MemManage
    Default_Handler, // BusFault
    Default_Handler, // UsageFault
    0, 0, 0, 0,
    Default_Handler, // SVC
    Default_Handler, // DebugMon
    0,
    Default_Handler, // PendSV
    SysTick_Handler,
    D4, D2,            // IRQ 0..5
    EXTI0_IRQHandler,  // IRQ 6
    D16, D8, D4, D2,   // IRQ 7..36
    USART1_IRQHandler, // IRQ 37
    D32, D8, D4,       // IRQ 38..81
};
