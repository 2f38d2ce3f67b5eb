/* The fuzzy scheduler's exact hot path: see hha_fuzzy.h. Each function names the Python
 * function of hha_ctrl/fuzzy/ it mirrors; the arithmetic is written in the same order
 * so that the results are the same doubles. Build with -ffp-contract=off (no fused
 * multiply-add), as fmu/compiler.py does. */
#include <math.h>

#include "hha_fuzzy.h"

size_t hha_fuzzy_size(void) { return sizeof(hha_fuzzy); }

/* hot_path.InputGrid.cell: x (clipped to the universe) lies between uniform sets i and
 * i + 1, at t. */
static int cell(double x, const hha_fuzzy_grid *g, double *t) {
    if (x <= g->lo) return *t = 0.0, 0;
    if (x >= g->hi) return *t = 1.0, g->last;
    const double u = (x - g->lo) * g->inv_step;
    const int i = (int)u; /* u > 0: truncation is Python's int() */
    if (i > g->last) return *t = 1.0, g->last;
    *t = u - i;
    return i;
}

/* exact.PartitionCentroid.block_moments */
static void partition_moments(const hha_fuzzy *f, const double *h, int kmin, int kmax,
                              double *mom, double *area) {
    double a = 0.0, m = 0.0;
    for (int k = kmin; k < kmax; k++) {
        const double c = h[k];
        if (c > 0.0) {
            const double fk = c - 0.5 * c * c;
            a += f->width[k] * fk;
            m += f->p_coef[k] * fk + f->q_coef[k] * c * (0.5 - c * c / 6.0);
        }
    }
    for (int k = kmin; k < kmax - 1; k++) {
        const double c = h[k], d = h[k + 1];
        const double low = c < d ? c : d;
        if (low > 0.0) { /* low <= 1/2 here: T(low) = low - low^2 */
            const double g = low - low * low;
            a -= f->gap[k] * g;
            m -= f->gap_moment[k] * g;
        }
    }
    *mom = m, *area = a;
}

/* exact.TranslateCentroid._integrate: winner t's trapezoid from its takeover point x[t] to the
 * next winner's, cut to [lo, hi], one linear piece after the other. */
static void translate_integrate(const hha_fuzzy *f, const double *peak, const double *cut,
                                const double *x, int n, double *mom, double *area) {
    const double lo = f->lo, hi = f->hi, wl = f->wl, wr = f->wr;
    double area2 = 0.0, mom6 = 0.0; /* twice the area, six times the moment */
    for (int t = 0; t < n; t++) {
        const double p = peak[t], h = cut[t];
        double u = x[t], v = t + 1 < n ? x[t + 1] : hi;
        u = u < lo ? lo : u;
        v = v > hi ? hi : v;
        const double a = p - wl, b1 = a + wl * h; /* left foot; the top is [b1, b2] */
        if (u < a) u = a;
        if (u < b1 && u < v) { /* rising edge y = s / wl, s = x - a */
            const double x1 = v < b1 ? v : b1, s0 = u - a, s1 = x1 - a;
            const double q = s1 * s1 - s0 * s0;
            area2 += q * f->inv_wl;
            mom6 += (3.0 * a * q + 2.0 * (s1 * s1 * s1 - s0 * s0 * s0)) * f->inv_wl;
            u = x1;
        }
        const double c = p + wr, b2 = c - wr * h; /* right foot */
        if (u < b2 && u < v) { /* top y = h */
            const double x1 = v < b2 ? v : b2;
            area2 += 2.0 * h * (x1 - u);
            mom6 += 3.0 * h * (x1 * x1 - u * u);
            u = x1;
        }
        if (v > c) v = c;
        if (u < v) { /* falling edge y = s / wr, s = c - x (here u >= b2) */
            const double s0 = c - u, s1 = c - v;
            const double q = s0 * s0 - s1 * s1;
            area2 += q * f->inv_wr;
            mom6 += (3.0 * c * q - 2.0 * (s0 * s0 * s0 - s1 * s1 * s1)) * f->inv_wr;
        }
    }
    *mom = mom6 / 6.0, *area = 0.5 * area2;
}

/* exact.TranslateCentroid.block_moments: the upper envelope of the fired sets kmin <= k < kmax
 * by a stack of winners (peak, cut, where it takes over), then its integral. */
static void translate_moments(const hha_fuzzy *f, const double *h, int kmin, int kmax,
                              double *mom, double *area) {
    double peak[HHA_FUZZY_MAX_SETS], cut[HHA_FUZZY_MAX_SETS], from[HHA_FUZZY_MAX_SETS];
    int n = 0;
    for (int k = kmin; k < kmax; k++) {
        const double hj = h[k];
        if (!(hj > 0.0)) continue;
        const double pj = f->peaks[k];
        double x = -INFINITY;
        while (n > 0) { /* the bottom one takes over at -inf: the stack never empties */
            const double pi = peak[n - 1], hi = cut[n - 1], xi = from[n - 1];
            const double d = pj - pi, y = 1.0 - d * f->inv_sum; /* tents' crossing y_ij */
            if (y <= hi && y <= hj) x = pi + f->x_share * d;   /* x_ij */
            else if (hi <= hj) x = pj - f->wl * (1.0 - hi);    /* j's rising edge at i's cut */
            else x = pi + f->wr * (1.0 - hj);                  /* i's falling edge at j's cut */
            if (x > xi) break;
            n--; /* c_bj <= c_ab: b is never above both neighbours */
        }
        peak[n] = pj, cut[n] = hj, from[n] = x, n++;
    }
    translate_integrate(f, peak, cut, from, n, mom, area);
}

static int imin(int a, int b) { return a < b ? a : b; }
static int imax(int a, int b) { return a > b ? a : b; }

/* hot_path.HotPathTable.joint: lambda of one joint from e (m) and e' (m/s). */
static int joint(const hha_fuzzy *f, double e, double de, double *lam) {
    if (isnan(e) || isnan(de)) return HHA_FUZZY_NAN_INPUT;
    double t, v, h[HHA_FUZZY_MAX_SETS] = {0.0}, mom, area;
    const int i = cell(e, &f->e, &t), j = cell(de, &f->r, &v);
    /* the block's sets: HotPathTable._blocks[j][i] and its _ranges (kmin, kmax) */
    const int k00 = f->rules[j][i], k01 = f->rules[j][i + 1];
    const int k10 = f->rules[j + 1][i], k11 = f->rules[j + 1][i + 1];
    const int kmin = imin(imin(k00, k01), imin(k10, k11));
    const int kmax = imax(imax(k00, k01), imax(k10, k11)) + 1;
    const double te = 1.0 - t, tr = 1.0 - v;
    double m;
    h[k00] = tr < te ? tr : te;
    m = tr < t ? tr : t;
    if (m > h[k01]) h[k01] = m;
    m = v < te ? v : te;
    if (m > h[k10]) h[k10] = m;
    m = v < t ? v : t;
    if (m > h[k11]) h[k11] = m;
    if (f->kind == HHA_FUZZY_PARTITION) partition_moments(f, h, kmin, kmax, &mom, &area);
    else translate_moments(f, h, kmin, kmax, &mom, &area);
    if (area == 0.0) return HHA_FUZZY_NO_AREA;
    *lam = mom / area;
    return HHA_FUZZY_OK;
}

/* FuzzyScheduler.evaluate on the hot path: tuple(map(HotPathTable.joint, e, de)). */
int hha_fuzzy_lambda3(const hha_fuzzy *f, const double in[6], double lam[3]) {
    double out[3];
    for (int j = 0; j < 3; j++) {
        const int code = joint(f, in[j], in[3 + j], &out[j]);
        if (code != HHA_FUZZY_OK) return code;
    }
    for (int j = 0; j < 3; j++) lam[j] = out[j];
    return HHA_FUZZY_OK;
}
