/* stm32f407vg.ld - ST STM32F407VG (Cortex-M4F, 168 MHz): 1 MiB flash at
 * 0x08000000, 192 KiB RAM = 128 KiB SRAM1+SRAM2 (contiguous, 0x20000000)
 * + 64 KiB core-coupled RAM (0x10000000, CPU only, no DMA). The image uses
 * the 128 KiB SRAM; the CCM is left free (a second agent, or the stack).
 * The STM32F405 of QEMU's netduinoplus2 board has the same memory map. */
MEMORY
{
  FLASH  (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM    (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
  CCMRAM (rw)  : ORIGIN = 0x10000000, LENGTH = 64K
}
INCLUDE apq_sections.ld
