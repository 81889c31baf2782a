/* uart_stm32.h - USART1 of an STM32F4 (PA9 TX, PA10 RX), 115200 8N1.
 *
 * Receive is interrupt-driven: the RXNE interrupt (USART1 is IRQ 37 on the
 * STM32F405/407) moves each byte into a 256-byte ring; the main loop takes
 * them out with uart_getc. Transmit is polled (wait for TXE, write DR): a
 * frame is at most 101 bytes, and the robot has nothing else to do while
 * its answer goes out. QEMU's netduinoplus2 connects its first -serial
 * chardev to this USART and models the RXNE interrupt (firmware/README.md). */
#ifndef UART_STM32_H
#define UART_STM32_H

#include <stddef.h>
#include <stdint.h>

/* Clocks, pins, baud rate for the reset clock (16 MHz HSI), RX interrupt. */
void uart_init(void);
/* The next received byte, or -1 when the ring is empty. */
int uart_getc(void);
void uart_write(const uint8_t *data, size_t len);
/* Sleep (WFI) until a byte is waiting; returns at once if one already is. */
void uart_wait(void);
/* Bytes lost: the USART overran (ORE) or the ring was full. */
uint32_t uart_overruns(void);

void USART1_IRQHandler(void);

#endif
