/* The fuzzy scheduler's exact hot path in C: the twin of hha_ctrl/fuzzy/hot_path.py's
 * HotPathTable.joint
 * (uniform input partitions, fuzzification by index arithmetic, one 2 x 2 block of rules)
 * with the closed-form centroids (hha_ctrl/fuzzy/exact.py) PartitionCentroid.block_moments
 * and TranslateCentroid.block_moments/_integrate. The same floating-point operations in the
 * same order, so lambda comes out as the same doubles (tests/test_ctrl_native.py).
 * hha_ctrl/fuzzy/compiled.py fills the hha_fuzzy struct from a HotPathTable. */
#ifndef HHA_FUZZY_H
#define HHA_FUZZY_H

#include <stddef.h>

#define HHA_FUZZY_MAX_SETS 16 /* sets per variable; larger configurations stay in Python */

/* An InputGrid (min, max, 1/step, n - 2) of one input. */
typedef struct {
    double lo, hi, inv_step;
    int last;
} hha_fuzzy_grid;

enum { HHA_FUZZY_PARTITION = 1, HHA_FUZZY_TRANSLATE = 2 }; /* which closed form */

typedef struct {
    hha_fuzzy_grid e, r; /* inputs: e (m) and e' (m/s) */
    int n_terms;         /* output sets */
    int kind;            /* HHA_FUZZY_PARTITION or HHA_FUZZY_TRANSLATE */
    int rules[HHA_FUZZY_MAX_SETS][HHA_FUZZY_MAX_SETS]; /* [rate set][error set] -> output set */
    /* PartitionCentroid: width, p_coef, q_coef per set; gap, gap_moment per neighbours */
    double width[HHA_FUZZY_MAX_SETS], p_coef[HHA_FUZZY_MAX_SETS], q_coef[HHA_FUZZY_MAX_SETS];
    double gap[HHA_FUZZY_MAX_SETS], gap_moment[HHA_FUZZY_MAX_SETS];
    /* TranslateCentroid: peaks (m/s^2), wl, wr, inv_sum = 1/(wl+wr), x_share = wr/(wl+wr),
     * lo, hi, inv_wl = 1/wl, inv_wr = 1/wr */
    double peaks[HHA_FUZZY_MAX_SETS];
    double wl, wr, inv_sum, x_share, lo, hi, inv_wl, inv_wr;
} hha_fuzzy;

/* sizeof(hha_fuzzy), so the ctypes mirror can check its layout. */
size_t hha_fuzzy_size(void);

enum {
    HHA_FUZZY_OK = 0,
    HHA_FUZZY_NAN_INPUT = 1, /* an input is NaN (Python's int(nan) raises ValueError) */
    HHA_FUZZY_NO_AREA = 2    /* the aggregate's area is 0 (Python: ZeroDivisionError) */
};

/* lambda (m/s^2) of three joints: in = (e1, e2, e3 m, e'1, e'2, e'3 m/s); the
 * FuzzyScheduler.evaluate of the exact hot path. lam is written only on HHA_FUZZY_OK; on
 * another code the caller lets the Python twin raise its error. */
int hha_fuzzy_lambda3(const hha_fuzzy *f, const double in[6], double lam[3]);

#endif
