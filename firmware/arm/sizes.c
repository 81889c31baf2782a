/* sizes.c - the sizes make size reports, as symbol sizes nm can read.
 * Never linked into an image: compiled alone, once per build, for nm -S. */
#include "apq_link.h"

char apq_sizeof_agent[sizeof(apq_agent_t)];
#if APQ_LEARNER_MULTI
/* The N-robot learner's value store: states (keys, histories) and values
 * (keys, Q); "q" is the values' Q, "value_keys" their keys. */
char apq_sizeof_q[sizeof(((apq_agent_t *)0)->value_q)];
char apq_sizeof_value_keys[sizeof(((apq_agent_t *)0)->value_key)];
char apq_sizeof_hist_bits[sizeof(((apq_agent_t *)0)->state_hist_lo)
#if APQ_HIST_HIGH
                          + sizeof(((apq_agent_t *)0)->state_hist_hi)
#endif
];
char apq_sizeof_hist_len[sizeof(((apq_agent_t *)0)->state_hist_len)];
char apq_sizeof_keys[sizeof(((apq_agent_t *)0)->state_key)];
char apq_sizeof_slots[APQ_STATE_SLOTS];
char apq_sizeof_values[APQ_VALUE_SLOTS];
#elif APQ_QSTORE_SPARSE
/* The sparse store: the same parts per slot, plus the keys. */
char apq_sizeof_q[sizeof(((apq_agent_t *)0)->slot_q)];
char apq_sizeof_hist_bits[sizeof(((apq_agent_t *)0)->slot_hist_bits)];
char apq_sizeof_hist_len[sizeof(((apq_agent_t *)0)->slot_hist_len)];
char apq_sizeof_keys[sizeof(((apq_agent_t *)0)->slot_key)];
char apq_sizeof_slots[APQ_SLOTS];
#else
char apq_sizeof_q[sizeof(((apq_agent_t *)0)->q)];
char apq_sizeof_hist_bits[sizeof(((apq_agent_t *)0)->hist_bits)];
char apq_sizeof_hist_len[sizeof(((apq_agent_t *)0)->hist_len)];
#endif
char apq_sizeof_link[sizeof(apq_link_t)];
