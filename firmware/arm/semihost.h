/* semihost.h - ARM semihosting (debugger or QEMU console), test images only.
 * A BKPT 0xAB without a debugger attached is a hard fault, so the robot
 * image never uses it; the vector image does, to report under QEMU. */
#ifndef SEMIHOST_H
#define SEMIHOST_H

void semihost_write0(const char *s);
/* End the session: QEMU exits 0 when ok != 0, else 1. */
void semihost_exit(int ok) __attribute__((noreturn));

#endif
