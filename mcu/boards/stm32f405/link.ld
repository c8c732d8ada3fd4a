/* SPDX-License-Identifier: MIT */
/* STM32F405 linker script. The regions are the firmware's budget (32 KiB flash, 16 KiB RAM), not
   the chip's 1 MiB / 192 KiB, so the link fails as soon as the budget is exceeded. */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 32K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 16K
}

_stack_size = 4K;

SECTIONS
{
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
  .text : {
    *(.text*)
    *(.rodata*)
    . = ALIGN(4);
  } > FLASH
  .ARM.exidx : { *(.ARM.exidx*) } > FLASH
  _sidata = LOADADDR(.data);
  .data : {
    . = ALIGN(4);
    _sdata = .;
    *(.data*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH
  .bss (NOLOAD) : {
    . = ALIGN(4);
    _sbss = .;
    *(.bss*)
    *(COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM
  /* The stack is reserved here so the RAM budget counts it. */
  .stack (NOLOAD) : {
    . = ALIGN(8);
    . = . + _stack_size;
    _estack = .;
  } > RAM
}
