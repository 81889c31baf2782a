/* apq_sections.ld - section placement shared by every part script.
 * The part script defines the FLASH and RAM regions and INCLUDEs this.
 * RAM from the bottom: .data, .bss (the agent, its Q table), then a
 * reservation (.stack) of APQ_STACK_SIZE bytes. The stack pointer starts
 * at the top of RAM and grows down into the free RAM above .bss, which the
 * reservation guarantees is at least APQ_STACK_SIZE bytes: an image whose
 * RAM does not fit fails to link ("region `RAM' overflowed by N bytes"). */
ENTRY(Reset_Handler)
APQ_STACK_SIZE = DEFINED(APQ_STACK_SIZE) ? APQ_STACK_SIZE : 2048;

SECTIONS
{
  /* The 16 system vectors (startup.c), then the device IRQs of an image
   * that has interrupt handlers (uart_stm32.c): one table at 0x08000000. */
  .isr_vector : { KEEP(*(.isr_vector)) KEEP(*(.isr_vector_irq)) } > FLASH

  .text : {
    *(.text .text.*)
    *(.glue_7) *(.glue_7t) *(.vfp11_veneer) *(.v4_bx)
  } > FLASH

  .rodata : {
    . = ALIGN(4);
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH

  _sidata = LOADADDR(.data);
  .data : {
    . = ALIGN(4);
    _sdata = .;
    *(.data .data.*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH

  .bss (NOLOAD) : {
    . = ALIGN(4);
    _sbss = .;
    *(.bss .bss.*) *(COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM

  /* The stack reservation: counts against RAM at link time. */
  .stack (NOLOAD) : {
    . = ALIGN(8);
    . = . + APQ_STACK_SIZE;
    . = ALIGN(8);
  } > RAM
  _estack = ORIGIN(RAM) + LENGTH(RAM);
  ASSERT(_estack - APQ_STACK_SIZE >= _ebss, "stack collides with .bss")

  /* No heap: nothing may ask for one. */
  PROVIDE(end = 0);
  /DISCARD/ : { *(.ARM.attributes.discard) }
}
