/* ram64k.ld - a budget check, not a part: the STM32F407VG flash map with
 * only 64 KiB of RAM at 0x20000000 (the class of a 64 KiB-RAM Cortex-M4). An
 * image that links against it fits a 64 KiB-RAM part with its stack. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 64K
}
INCLUDE apq_sections.ld
