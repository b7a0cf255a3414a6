/* OpenCM 9.04 (STM32F103CB): the ROBOTIS bootloader occupies the start of the 128 KB flash; the sketch gets
   116,736 B from 0x08003000 (12 KB in), and the 20 KB of SRAM. The linker itself refuses an image that
   does not fit. Stack: 2 KB reserved at the top of RAM. */
ENTRY(Reset_Handler)
MEMORY {
  FLASH (rx) : ORIGIN = 0x08003000, LENGTH = 116736
  RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 20480
}
_stack_size = 2048;
_estack = ORIGIN(RAM) + LENGTH(RAM);
SECTIONS {
  .isr_vector : { KEEP(*(.isr_vector)) } > FLASH
  .text : { *(.text*) *(.rodata*) KEEP(*(.init)) KEEP(*(.fini)) . = ALIGN(4); } > FLASH
  .ARM.exidx : { *(.ARM.exidx*) } > FLASH
  .preinit_array : { PROVIDE_HIDDEN(__preinit_array_start = .); KEEP(*(.preinit_array*)); PROVIDE_HIDDEN(__preinit_array_end = .); } > FLASH
  .init_array : { PROVIDE_HIDDEN(__init_array_start = .); KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array*)); PROVIDE_HIDDEN(__init_array_end = .); } > FLASH
  .fini_array : { KEEP(*(.fini_array*)) } > FLASH
  _sidata = LOADADDR(.data);
  .data : { _sdata = .; *(.data*) . = ALIGN(4); _edata = .; } > RAM AT > FLASH
  .bss (NOLOAD) : { _sbss = .; __bss_start__ = .; *(.bss*) *(COMMON) . = ALIGN(4); _ebss = .; __bss_end__ = .; } > RAM
  ._stack (NOLOAD) : { . = ALIGN(8); . = . + _stack_size; } > RAM
  end = _ebss;
  _end = _ebss;
}
