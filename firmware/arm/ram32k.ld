/* ram32k.ld - a budget check, not a part: the STM32F407VG flash map with
 * only 32 KiB of RAM at 0x20000000 (the class of a 32 KiB-RAM Cortex-M4). An
 * image that links against it fits a 32 KiB-RAM part with its stack. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 32K
}
INCLUDE apq_sections.ld
