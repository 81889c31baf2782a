/* vec_data.c - the checked-in vector sets (tests/vectors/q<bits>/), compiled in.
 * The include path picks the directory of the build's Q width. */
#include "vec.h"

#define VEC_FILE "5x5_informed.vec"
#define VEC_ID informed
#include "vec_set.inc"

#define VEC_FILE "5x5_uninformed.vec"
#define VEC_ID uninformed
#include "vec_set.inc"

#define VEC_SET(id, label) {label, id##_params, id##_obs, sizeof id##_obs / sizeof id##_obs[0], \
    id##_cks, sizeof id##_cks / sizeof id##_cks[0], id##_q, sizeof id##_q / sizeof id##_q[0]}

const vec_set_t vec_sets[] = {
    VEC_SET(informed, "5x5 informed"),
    VEC_SET(uninformed, "5x5 uninformed"),
};
const size_t vec_n_sets = sizeof vec_sets / sizeof vec_sets[0];
