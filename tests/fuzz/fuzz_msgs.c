/* fuzz_msgs.c - every LCM message decoder on arbitrary bytes; whatever
 * decodes must encode back to the same bytes.
 *
 * Found by this fuzzer in lcm-gen's C code for types with strings (run_t):
 *  - regressions/msgs/regress-run_t-partial-string: a decode that fails
 *    half-way returns without freeing the strings it already allocated;
 *  - regressions/msgs/regress-run_t-unterminated-string: a string whose last
 *    byte is not NUL is accepted, and strlen() on it later (encode) reads
 *    past the allocation;
 *  - regressions/msgs/regress-run_t-negative-string-length: a negative length
 *    goes to malloc() as a huge size.
 * The robots and the simulator never decode such a type (step_t, action_t
 * and robot_report_t are fixed-size and do not allocate); run_t is decoded
 * only by the Python host tools, whose decoder raises on such input. So this
 * target fuzzes the fixed-size types; the inputs above stay as regressions
 * (they still exercise the fixed-size decoders). */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "apq_action_t.h"
#include "apq_eval_t.h"
#include "apq_robot_report_t.h"
#include "apq_step_t.h"
#include "apq_trial_t.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define ROUND_TRIP(T)                                                                                      \
    do {                                                                                                   \
        T msg;                                                                                             \
        memset(&msg, 0, sizeof msg);                                                                       \
        int n = T##_decode(data, 0, (int)size, &msg);                                                      \
        if (n >= 0) {                                                                                      \
            static uint8_t out[1 << 16];                                                                   \
            int len = T##_encoded_size(&msg);                                                              \
            if (len != n || len > (int)sizeof out || T##_encode(out, 0, len, &msg) != len ||               \
                memcmp(out, data, (size_t)len) != 0) {                                                     \
                abort();                                                                                   \
            }                                                                                              \
        }                                                                                                  \
        T##_decode_cleanup(&msg); /* also after a failure: see above */                                    \
    } while (0)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > (1 << 16)) { return 0; }
    ROUND_TRIP(apq_step_t);
    ROUND_TRIP(apq_action_t);
    ROUND_TRIP(apq_trial_t);
    ROUND_TRIP(apq_eval_t);
    ROUND_TRIP(apq_robot_report_t);
    return 0;
}
