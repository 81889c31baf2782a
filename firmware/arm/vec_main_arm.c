/* vec_main_arm.c - the vector image: replay, report over semihosting, exit. */
#include "semihost.h"
#include "vec.h"

static void out(const char *line)
{
    semihost_write0(line);
    semihost_write0("\n");
}

int main(void)
{
    semihost_exit(vec_run_all(out));
}
