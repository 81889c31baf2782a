/* uart_stm32.c - USART1 driver: RXNE interrupt into a ring, polled TX.
 *
 * Register addresses and bits are the STM32F405/407 reference manual's
 * (RM0090). QEMU's model (hw/char/stm32f2xx_usart.c) implements SR, DR,
 * BRR, CR1-3; its RCC and GPIO are unimplemented devices that ignore
 * writes, so the clock and pin set-up below matter only on a board. */
#include "uart_stm32.h"

#define REG32(addr) (*(volatile uint32_t *)(uintptr_t)(addr))

/* RCC: enable clocks of GPIOA (AHB1) and USART1 (APB2). */
#define RCC_AHB1ENR REG32(0x40023830u)
#define RCC_APB2ENR REG32(0x40023844u)
#define RCC_AHB1ENR_GPIOAEN (1u << 0)
#define RCC_APB2ENR_USART1EN (1u << 4)
/* GPIOA: PA9 and PA10 in alternate function 7 (USART1). */
#define GPIOA_MODER REG32(0x40020000u)
#define GPIOA_PUPDR REG32(0x4002000Cu)
#define GPIOA_AFRH REG32(0x40020024u)
/* USART1 */
#define USART1_BASE 0x40011000u
#define USART_SR REG32(USART1_BASE + 0x00u)
#define USART_DR REG32(USART1_BASE + 0x04u)
#define USART_BRR REG32(USART1_BASE + 0x08u)
#define USART_CR1 REG32(USART1_BASE + 0x0Cu)
#define USART_CR2 REG32(USART1_BASE + 0x10u)
#define USART_CR3 REG32(USART1_BASE + 0x14u)
#define SR_ORE (1u << 3)
#define SR_RXNE (1u << 5)
#define SR_TXE (1u << 7)
#define CR1_RE (1u << 2)
#define CR1_TE (1u << 3)
#define CR1_RXNEIE (1u << 5)
#define CR1_UE (1u << 13)
/* NVIC: USART1 global interrupt is IRQ 37 (ISER1 bit 5). */
#define USART1_IRQN 37u
#define NVIC_ISER(n) REG32(0xE000E100u + 4u * (n))

/* 16 MHz HSI (the clock after reset; this image sets up no PLL), oversampling
 * by 16: USARTDIV = 16e6 / (16 * 115200) = 8.68 -> mantissa 8, fraction 11
 * (8 + 11/16 = 8.6875, 0.08% fast). */
#define UART_BRR_115200_AT_16MHZ ((8u << 4) | 11u)

/* Single producer (the interrupt) and single consumer (the main loop):
 * head is written only by the ISR, tail only by the main loop; each is one
 * aligned halfword, so each side reads the other's index atomically. */
#define RING_SIZE 256u
_Static_assert((RING_SIZE & (RING_SIZE - 1u)) == 0, "power of two");
static uint8_t ring[RING_SIZE];
static volatile uint16_t ring_head, ring_tail;
static volatile uint32_t overruns;

void USART1_IRQHandler(void)
{
    uint32_t sr = USART_SR;
    if (sr & (SR_RXNE | SR_ORE)) {
        uint8_t byte = (uint8_t)USART_DR; /* reading SR then DR also clears ORE */
        if (sr & SR_ORE) { overruns++; }
        uint16_t head = ring_head;
        if ((uint16_t)(head - ring_tail) >= RING_SIZE) {
            overruns++; /* ring full: the lockstep's re-send brings the frame again */
        } else {
            ring[head % RING_SIZE] = byte;
            ring_head = (uint16_t)(head + 1u);
        }
    }
}

void uart_init(void)
{
    RCC_AHB1ENR |= RCC_AHB1ENR_GPIOAEN;
    RCC_APB2ENR |= RCC_APB2ENR_USART1EN;
    (void)RCC_APB2ENR; /* read back: the clock is on before the peripheral is touched */
    GPIOA_MODER = (GPIOA_MODER & ~((3u << 18) | (3u << 20))) | (2u << 18) | (2u << 20);
    GPIOA_PUPDR = (GPIOA_PUPDR & ~(3u << 20)) | (1u << 20); /* pull-up on RX: an open line idles high */
    GPIOA_AFRH = (GPIOA_AFRH & ~((0xFu << 4) | (0xFu << 8))) | (7u << 4) | (7u << 8);
    USART_CR1 = 0;
    USART_CR2 = 0; /* 1 stop bit */
    USART_CR3 = 0; /* no flow control, no DMA */
    USART_BRR = UART_BRR_115200_AT_16MHZ;
    ring_head = ring_tail = 0;
    overruns = 0;
    USART_CR1 = CR1_UE | CR1_TE | CR1_RE | CR1_RXNEIE; /* 8 data bits, no parity */
    NVIC_ISER(USART1_IRQN / 32u) = 1u << (USART1_IRQN % 32u);
}

int uart_getc(void)
{
    uint16_t tail = ring_tail;
    if (tail == ring_head) { return -1; }
    uint8_t byte = ring[tail % RING_SIZE];
    ring_tail = (uint16_t)(tail + 1u);
    return byte;
}

void uart_write(const uint8_t *data, size_t len)
{
    for (size_t i = 0; i < len; i++) {
        while (!(USART_SR & SR_TXE)) { }
        USART_DR = data[i];
    }
}

void uart_wait(void)
{
    /* With interrupts masked, a byte arriving between the test and the WFI
     * still wakes the WFI (a pending interrupt does), and its handler runs
     * as soon as they are unmasked: no byte can be slept through. */
    __asm__ volatile("cpsid i" ::: "memory");
    if (ring_tail == ring_head) { __asm__ volatile("wfi" ::: "memory"); }
    __asm__ volatile("cpsie i" ::: "memory");
}

uint32_t uart_overruns(void) { return overruns; }

/* The device interrupts 0..37 of the vector table, placed right after the
 * 16 system vectors of startup.c (apq_sections.ld keeps .isr_vector_irq
 * behind .isr_vector). Only USART1 has a handler; the rest never fire
 * because nothing enables them. */
void Default_Handler(void);
#define H_ (uintptr_t)Default_Handler
#define H8_ H_, H_, H_, H_, H_, H_, H_, H_
__attribute__((section(".isr_vector_irq"), used))
const uintptr_t apq_irq_vectors[USART1_IRQN + 1u] = {
    H8_, H8_, H8_, H8_, H_, H_, H_, H_, H_, /* IRQ 0..36 */
    (uintptr_t)USART1_IRQHandler,           /* IRQ 37 */
};
