/* vec_main_host.c - the vector runner on the host: the same replay, stdout. */
#include <stdio.h>

#include "vec.h"

static void out(const char *line)
{
    puts(line);
}

int main(void)
{
    int ok = vec_run_all(out);
    fflush(stdout);
    return ok ? 0 : 1;
}
