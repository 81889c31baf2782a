/* proc_fault.c - drop or duplicate a message, from a seeded stream. */
#include "proc_fault.h"

#include "q16_double.h"

void proc_fault_init(proc_fault_t *f, double drop_rate, double dup_rate, uint64_t seed)
{
    rng_seed(&f->rng, seed);
    f->drop_q16 = q16_from_double(drop_rate);
    f->dup_q16 = q16_from_double(dup_rate);
    f->dropped = f->duplicated = 0;
}

int proc_fault_copies(proc_fault_t *f)
{
    if (f->drop_q16 == 0 && f->dup_q16 == 0) { return 1; }
    if (rng_chance_q16(&f->rng, f->drop_q16)) {
        f->dropped++;
        return 0;
    }
    if (rng_chance_q16(&f->rng, f->dup_q16)) {
        f->duplicated++;
        return 2;
    }
    return 1;
}
