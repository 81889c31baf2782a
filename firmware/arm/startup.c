/* startup.c - minimal Cortex-M4 start-up: vector table and reset handler.
 *
 * Reset copies .data from flash, zeroes .bss and calls main(). No C library
 * start-up (crt0), no heap, no FPU enable (the build is soft float, so no
 * code touches the FPU). Exceptions other than reset park in a loop that a
 * debugger can see (fault_halt). Symbols come from apq_sections.ld. */
#include <stdint.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);

void Reset_Handler(void);
void Default_Handler(void);

void Default_Handler(void)
{
    for (;;) {
        __asm__ volatile("bkpt #0"); /* halt under a debugger; a hard fault without one */
    }
}

void Reset_Handler(void)
{
    uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;) { *dst++ = *src++; }
    for (uint32_t *dst = &_sbss; dst < &_ebss;) { *dst++ = 0u; }
    (void)main();
    for (;;) { __asm__ volatile("wfi"); }
}

/* The 16 Cortex-M4 system exceptions. The part's IRQs follow them in an
 * image that handles any (.isr_vector_irq, uart_stm32.c). */
__attribute__((section(".isr_vector"), used))
const uintptr_t apq_vector_table[16] = {
    (uintptr_t)&_estack,          /* initial SP: top of RAM */
    (uintptr_t)Reset_Handler,
    (uintptr_t)Default_Handler,   /* NMI */
    (uintptr_t)Default_Handler,   /* HardFault */
    (uintptr_t)Default_Handler,   /* MemManage */
    (uintptr_t)Default_Handler,   /* BusFault */
    (uintptr_t)Default_Handler,   /* UsageFault */
    0, 0, 0, 0,                   /* reserved */
    (uintptr_t)Default_Handler,   /* SVCall */
    (uintptr_t)Default_Handler,   /* DebugMonitor */
    0,                            /* reserved */
    (uintptr_t)Default_Handler,   /* PendSV */
    (uintptr_t)Default_Handler,   /* SysTick */
};
