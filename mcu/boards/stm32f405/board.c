// SPDX-License-Identifier: MIT
// STM32F405 board support: clocks, pins, host UART, timebase, alarm, watchdog.
#include "board.h"

#include "../../protocol/rfc_proto.h"
#include "stm32f405_regs.h"

#ifndef RFC_HSE_HZ
#define RFC_HSE_HZ 8000000u // crystal on the LED controller board
#endif
#ifndef RFC_UART_BAUD
#define RFC_UART_BAUD 115200u
#endif
// Bounds on every wait for a hardware ready flag: QEMU does not model the RCC, and a dead
// crystal must not hang the board with its LEDs in an unknown state.
#define READY_SPINS 200000u

// Pin map. Channels 0..15: PE0..PE15, channels 16..23: PD0..PD7, trigger: PD8 (active low,
// as the IMX296 XTR input expects), strobe/VSYNC input: PA0 (EXTI0), pattern select: PA1,
// host UART: USART1 on PA9 (TX) / PA10 (RX).
#define TRIGGER_PIN 8u

static uint32_t wait_set(volatile uint32_t* reg, uint32_t mask, uint32_t value) {
    for (uint32_t i = 0; i < READY_SPINS; ++i)
        if ((*reg & mask) == value) return 1;
    return 0;
}

static uint8_t read_reset_cause(void) {
    uint32_t csr = RCC_CSR;
    uint8_t cause = 0;
    if (csr & RCC_CSR_PORRSTF) cause |= RFC_RESET_POWER;
    if (csr & RCC_CSR_PINRSTF) cause |= RFC_RESET_PIN;
    if (csr & RCC_CSR_SFTRSTF) cause |= RFC_RESET_SOFTWARE;
    if (csr & RCC_CSR_IWDGRSTF) cause |= RFC_RESET_WATCHDOG;
    if (csr & RCC_CSR_BORRSTF) cause |= RFC_RESET_BROWNOUT;
    RCC_CSR = csr | RCC_CSR_RMVF;
    return cause;
}

static void clocks_init(board_clocks* k) {
    // On silicon HSION and HSIRDY read 1 out of reset; a register that reads all zero means
    // there is no RCC behind it: QEMU's netduinoplus2, whose SysTick runs at its fixed 168 MHz
    // system clock and whose timers count at 1 GHz.
    if (RCC_CR == 0) {
        k->sysclk_hz = 168000000u;
        k->tick_hz = 100000000u; // TIM5 prescaled by 10 below
        k->pclk2_hz = 84000000u;
        k->flags |= RFC_BOARD_EMULATED;
        return;
    }
    k->reset_cause = read_reset_cause();
    k->sysclk_hz = 16000000u; // HSI, the fallback if the crystal does not start
    k->tick_hz = 16000000u;
    k->pclk2_hz = 16000000u;
    RCC_CR |= RCC_CR_HSEON;
    if (!wait_set(&RCC_CR, RCC_CR_HSERDY, RCC_CR_HSERDY)) {
        k->flags |= RFC_BOARD_HSE_FAIL;
        return;
    }
    // VCO input 1 MHz, VCO 336 MHz, SYSCLK 168 MHz (P = 2), 48 MHz for USB (Q = 7).
    RCC_PLLCFGR = (RFC_HSE_HZ / 1000000u) | (336u << 6) | (0u << 16) | RCC_PLLCFGR_SRC_HSE |
                  (7u << 24);
    RCC_CR |= RCC_CR_PLLON;
    if (!wait_set(&RCC_CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY)) {
        k->flags |= RFC_BOARD_HSE_FAIL;
        return;
    }
    FLASH_ACR = FLASH_ACR_5WS | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN;
    RCC_CFGR = RCC_CFGR_PPRE1_DIV4 | RCC_CFGR_PPRE2_DIV2 | RCC_CFGR_SW_PLL;
    if (!wait_set(&RCC_CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL)) {
        RCC_CFGR = 0; // back to HSI, prescalers 1
        k->flags |= RFC_BOARD_HSE_FAIL;
        return;
    }
    k->sysclk_hz = 168000000u;
    k->tick_hz = 84000000u; // APB1 timers: 2 x 42 MHz
    k->pclk2_hz = 84000000u;
}

void board_leds_off_now(void) {
    GPIO_BSRR(GPIOE_BASE) = 0xFFFFu << 16;
    GPIO_BSRR(GPIOD_BASE) = 0xFFu << 16;
}

static void pins_init(void) {
    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOA | RCC_AHB1ENR_GPIOD | RCC_AHB1ENR_GPIOE;
    // Output levels first, directions second: the pins never drive an LED on, and the
    // trigger never produces a spurious exposure.
    board_leds_off_now();
    GPIO_BSRR(GPIOD_BASE) = 1u << TRIGGER_PIN;
    GPIO_OSPEEDR(GPIOE_BASE) = 0xAAAAAAAAu; // fast edges: on-time accuracy is the point
    GPIO_OSPEEDR(GPIOD_BASE) = (GPIO_OSPEEDR(GPIOD_BASE) & ~0x3FFFFu) | 0x2AAAAu;
    GPIO_MODER(GPIOE_BASE) = 0x55555555u;
    GPIO_MODER(GPIOD_BASE) = (GPIO_MODER(GPIOD_BASE) & ~0x3FFFFu) | 0x15555u;
    // PA0/PA1 inputs with pull-down (no strobe, slot 0 when unconnected); PA9/PA10 AF7.
    GPIO_PUPDR(GPIOA_BASE) = (GPIO_PUPDR(GPIOA_BASE) & ~0xFu) | 0xAu;
    GPIO_AFRH(GPIOA_BASE) = (GPIO_AFRH(GPIOA_BASE) & ~0xFF0u) | 0x770u;
    GPIO_MODER(GPIOA_BASE) = (GPIO_MODER(GPIOA_BASE) & ~(0xFu | (0xFu << 18))) | (0xAu << 18);
}

// ---- UART: RX by interrupt into a ring, TX polled by the main loop.
static volatile uint8_t rx_ring[256];
static volatile uint8_t rx_head, rx_tail;
static volatile uint32_t rx_overruns;

void USART1_IRQHandler(void) {
    uint32_t sr = USART_SR(USART1_BASE);
    if (sr & (USART_SR_RXNE | USART_SR_ORE)) {
        uint8_t b = (uint8_t)USART_DR(USART1_BASE); // also clears ORE after the SR read
        if (sr & USART_SR_ORE) rx_overruns++;
        uint8_t next = (uint8_t)(rx_head + 1u);
        if (next == rx_tail) {
            rx_overruns++;
        } else {
            rx_ring[rx_head] = b;
            rx_head = next;
        }
    }
}

size_t board_uart_take(uint8_t* out, size_t max, uint32_t* overruns) {
    size_t n = 0;
    while (n < max && rx_tail != rx_head) {
        out[n++] = rx_ring[rx_tail];
        rx_tail = (uint8_t)(rx_tail + 1u);
    }
    __asm volatile("cpsid i" ::: "memory");
    *overruns = rx_overruns;
    rx_overruns = 0;
    __asm volatile("cpsie i" ::: "memory");
    return n;
}

bool board_uart_try_put(uint8_t byte) {
    if (!(USART_SR(USART1_BASE) & USART_SR_TXE)) return false;
    USART_DR(USART1_BASE) = byte;
    return true;
}

static void uart_init(const board_clocks* k) {
    RCC_APB2ENR |= RCC_APB2ENR_USART1;
    // Oversampling by 16: BRR holds USARTDIV in 12.4 fixed point, i.e. pclk / baud.
    USART_BRR(USART1_BASE) = (k->pclk2_hz + RFC_UART_BAUD / 2u) / RFC_UART_BAUD;
    USART_CR1(USART1_BASE) = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE | USART_CR1_RXNEIE;
    NVIC_IPR8(IRQ_USART1) = 0x40; // below the timing interrupts
    NVIC_ISER(IRQ_USART1 / 32u) = 1u << (IRQ_USART1 % 32u);
}

// ---- Timebase: TIM5 free-running, 32 bits, extended in software.
static uint32_t tb_last, tb_high;

static void timebase_init(const board_clocks* k) {
    RCC_APB1ENR |= RCC_APB1ENR_TIM5;
    TIM_PSC(TIM5_BASE) = (k->flags & RFC_BOARD_EMULATED) ? 9u : 0u;
    TIM_ARR(TIM5_BASE) = 0xFFFFFFFFu;
    TIM_EGR(TIM5_BASE) = TIM_EGR_UG; // loads the prescaler now rather than at the first wrap
    TIM_CR1(TIM5_BASE) = TIM_CR1_CEN;
    tb_last = TIM_CNT(TIM5_BASE);
}

uint64_t board_now(void) {
    uint32_t primask;
    __asm volatile("mrs %0, primask\n cpsid i" : "=r"(primask)::"memory");
    uint32_t cnt = TIM_CNT(TIM5_BASE);
    if (cnt < tb_last) tb_high++;
    tb_last = cnt;
    uint64_t now = ((uint64_t)tb_high << 32) | cnt;
    __asm volatile("msr primask, %0" ::"r"(primask) : "memory");
    return now;
}

// ---- Watchdog: about 250 ms (LSI ~32 kHz / 32 = 1 kHz, reload 250).
static void watchdog_init(void) {
    IWDG_KR = 0xCCCCu; // start (cannot be stopped afterwards)
    IWDG_KR = 0x5555u; // unlock PR/RLR
    IWDG_PR = 3u;
    IWDG_RLR = 250u;
    (void)wait_set(&IWDG_SR, 3u, 0u);
    IWDG_KR = 0xAAAAu;
}

void board_watchdog_feed(void) { IWDG_KR = 0xAAAAu; }

static void strobe_init(void) {
    RCC_APB2ENR |= RCC_APB2ENR_SYSCFG;
    SYSCFG_EXTICR1 &= ~0xFu; // EXTI0 <- PA0
    EXTI_RTSR |= 1u;
    EXTI_IMR |= 1u;
    NVIC_IPR8(IRQ_EXTI0) = 0x00; // same priority as SysTick: they never preempt each other
    NVIC_ISER(0) = 1u << IRQ_EXTI0;
}

void board_init(board_clocks* k) {
    k->flags = 0;
    k->reset_cause = 0;
    pins_init(); // before the clock switch: with the RCC reset values the ports still work
    clocks_init(k);
    timebase_init(k);
    uart_init(k);
    strobe_init();
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu); // SysTick priority 0 (highest)
    watchdog_init();
}
