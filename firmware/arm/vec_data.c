/* vec_data.c - the checked-in vector sets (tests/vectors/[sparse-]q<bits>/), compiled in.
 * The include path picks the directory of the build's store and Q width. */
#include "vec.h"

/* The file names: each store's vectors are of one map (firmware/arm/arm.mk,
 * VEC_MAP_dense and VEC_MAP_sparse). */
#if APQ_QSTORE_SPARSE
#define VEC_FILE_INFORMED "23x23_informed.vec"
#define VEC_FILE_UNINFORMED "23x23_uninformed.vec"
#else
#define VEC_FILE_INFORMED "5x5_informed.vec"
#define VEC_FILE_UNINFORMED "5x5_uninformed.vec"
#endif

#define VEC_FILE VEC_FILE_INFORMED
#define VEC_ID informed
#include "vec_set.inc"

#define VEC_FILE VEC_FILE_UNINFORMED
#define VEC_ID uninformed
#include "vec_set.inc"

#define VEC_SET(id, label) {label, id##_params, id##_obs, sizeof id##_obs / sizeof id##_obs[0], \
    id##_cks, sizeof id##_cks / sizeof id##_cks[0], id##_q, sizeof id##_q / sizeof id##_q[0]}

const vec_set_t vec_sets[] = {
    VEC_SET(informed, APQ_MAP_NAME " informed"),
    VEC_SET(uninformed, APQ_MAP_NAME " uninformed"),
};
const size_t vec_n_sets = sizeof vec_sets / sizeof vec_sets[0];
