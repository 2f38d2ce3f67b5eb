/* The control law of the controller FMU in C (see hha_controller.h). Each function names
 * the Python it mirrors; the arithmetic keeps Python's operations and their order
 * (left-to-right sums, no fused multiply-add). */
#include "hha_controller.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hha_controller_tables.h"

size_t hha_controller_size(void) { return sizeof(hha_controller); }
size_t hha_controller_params_size(void) { return sizeof(hha_controller_params); }
size_t hha_controller_state_size(void) { return sizeof(hha_controller_state); }
size_t hha_controller_output_size(void) { return sizeof(hha_controller_output); }

void hha_controller_default_params(hha_controller_params *p) { *p = hha_ctrl_defaults; }

/* ------------------------------------------------------------------ messages */

static void say(char *why, size_t n, const char *format, ...) {
    if (why == NULL || n == 0) return;
    va_list args;
    va_start(args, format);
    vsnprintf(why, n, format, args);
    va_end(args);
}

typedef struct {
    char s[40];
} text; /* one formatted number */

/* repr(x) of a Python float: the shortest digits that read back as x, in fixed notation
 * for 1e-4 <= |x| < 1e16 (with ".0" when integral), else as d.ddde+XX. */
static text repr(double x) {
    text out;
    if (isnan(x)) return (snprintf(out.s, sizeof out.s, "nan"), out);
    if (isinf(x)) return (snprintf(out.s, sizeof out.s, x > 0 ? "inf" : "-inf"), out);
    char e[40];
    for (int p = 1; p <= 17; p++) {
        snprintf(e, sizeof e, "%.*e", p - 1, x);
        if (strtod(e, NULL) == x) break;
    }
    char digits[24];
    int nd = 0, exponent;
    const char *c = e;
    int negative = (*c == '-');
    if (negative) c++;
    for (; *c != 'e'; c++)
        if (*c != '.') digits[nd++] = *c;
    exponent = atoi(c + 1);
    while (nd > 1 && digits[nd - 1] == '0') nd--;
    digits[nd] = '\0';
    int point = exponent + 1; /* digits d1 d2 ... = 0.d1d2... * 10^point */
    char *o = out.s;
    if (negative) *o++ = '-';
    if (point > -4 && point <= 16) {
        if (point <= 0) {
            o += sprintf(o, "0.");
            for (int i = 0; i < -point; i++) *o++ = '0';
            sprintf(o, "%s", digits);
        } else if (nd <= point) {
            o += sprintf(o, "%s", digits);
            for (int i = nd; i < point; i++) *o++ = '0';
            sprintf(o, ".0");
        } else {
            o += sprintf(o, "%.*s.%s", point, digits, digits + point);
        }
    } else {
        o += sprintf(o, "%c", digits[0]);
        if (nd > 1) o += sprintf(o, ".%s", digits + 1);
        sprintf(o, "e%c%02d", exponent < 0 ? '-' : '+', abs(exponent));
    }
    return out;
}

/* f"{v:g}" (Python's g and C's %g agree on finite values and inf, nan). */
static text g_format(double x) {
    text out;
    snprintf(out.s, sizeof out.s, "%g", x);
    return out;
}

/* ----------------------------------------------- eigenvalues (validation only) */

/* Largest |eigenvalue| of the n x n matrix a (n <= 5), for the stability checks that
 * Python makes with numpy.linalg.eigvals: the eigenvalues 1 + mu from the roots mu of the
 * characteristic polynomial (Faddeev-LeVerrier, after balancing by powers of two) of
 * a - I, found by Aberth-Ehrlich iteration. Not LAPACK's doubles: a triple root is
 * known only to about the cube root of the rounding error either way
 * (tests/test_ctrl_law_c.py measures the difference). */
#define HHA_CTRL_MAX_N 5

typedef struct {
    double re, im;
} cplx;

static cplx c_mul(cplx a, cplx b) { return (cplx){a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re}; }
static cplx c_div(cplx a, cplx b) {
    double d = b.re * b.re + b.im * b.im;
    return (cplx){(a.re * b.re + a.im * b.im) / d, (a.im * b.re - a.re * b.im) / d};
}
static cplx c_sub(cplx a, cplx b) { return (cplx){a.re - b.re, a.im - b.im}; }

static void balance(int n, double a[HHA_CTRL_MAX_N][HHA_CTRL_MAX_N]) {
    for (int done = 0, pass = 0; !done && pass < 100; pass++) {
        done = 1;
        for (int i = 0; i < n; i++) {
            double col = 0.0, row = 0.0;
            for (int j = 0; j < n; j++)
                if (j != i) col += fabs(a[j][i]), row += fabs(a[i][j]);
            if (col == 0.0 || row == 0.0) continue;
            double f = 1.0, total = col + row;
            while (col < row / 2.0) col *= 2.0, row /= 2.0, f *= 2.0;
            while (col > row * 2.0) col /= 2.0, row *= 2.0, f /= 2.0;
            if (col + row < 0.95 * total) {
                done = 0;
                for (int j = 0; j < n; j++) a[i][j] /= f, a[j][i] *= f;
            }
        }
    }
}

/* Monic characteristic polynomial: p[0] = 1, det(x I - a) = sum p[k] x^(n-k). */
static void char_poly(int n, double a[HHA_CTRL_MAX_N][HHA_CTRL_MAX_N], double *p) {
    double m[HHA_CTRL_MAX_N][HHA_CTRL_MAX_N] = {{0}}, am[HHA_CTRL_MAX_N][HHA_CTRL_MAX_N];
    p[0] = 1.0;
    for (int k = 1; k <= n; k++) {
        for (int i = 0; i < n; i++) m[i][i] += p[k - 1]; /* M_k = A M_(k-1) + p_(k-1) I */
        double trace = 0.0;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                double s = 0.0;
                for (int l = 0; l < n; l++) s += a[i][l] * m[l][j];
                am[i][j] = s;
            }
        for (int i = 0; i < n; i++) trace += am[i][i];
        p[k] = -trace / k;
        memcpy(m, am, sizeof m);
    }
}

static void poly_eval(int n, const double *p, cplx z, cplx *value, cplx *slope) {
    cplx v = {p[0], 0.0}, d = {0.0, 0.0};
    for (int k = 1; k <= n; k++) {
        d = c_mul(d, z);
        d.re += v.re, d.im += v.im;
        v = c_mul(v, z);
        v.re += p[k];
    }
    *value = v, *slope = d;
}

static double spectral_radius(int n, double a[HHA_CTRL_MAX_N][HHA_CTRL_MAX_N]) {
    double p[HHA_CTRL_MAX_N + 1];
    for (int i = 0; i < n; i++) a[i][i] -= 1.0; /* the roots mu of a - I: the eigenvalues */
    balance(n, a);                              /* of a sampled system cluster near 1 */
    char_poly(n, a, p);
    double bound = 0.0; /* Cauchy's bound on the roots */
    for (int k = 1; k <= n; k++) bound = fmax(bound, fabs(p[k]));
    bound += 1.0;
    cplx z[HHA_CTRL_MAX_N];
    for (int i = 0; i < n; i++) {
        double angle = 6.283185307179586 * (i + 0.25) / n;
        z[i] = (cplx){0.5 * bound * cos(angle), 0.5 * bound * sin(angle)};
    }
    for (int iteration = 0; iteration < 500; iteration++) {
        double largest = 0.0;
        for (int i = 0; i < n; i++) {
            cplx v, d, sum = {0.0, 0.0};
            poly_eval(n, p, z[i], &v, &d);
            if (v.re == 0.0 && v.im == 0.0) continue;
            cplx w = c_div(v, d);
            for (int j = 0; j < n; j++)
                if (j != i) {
                    cplx r = c_div((cplx){1.0, 0.0}, c_sub(z[i], z[j]));
                    sum.re += r.re, sum.im += r.im;
                }
            cplx ws = c_mul(w, sum);
            cplx step = c_div(w, (cplx){1.0 - ws.re, -ws.im});
            if (!isfinite(step.re) || !isfinite(step.im)) continue;
            z[i] = c_sub(z[i], step);
            largest = fmax(largest, hypot(step.re, step.im) / fmax(1.0, hypot(z[i].re, z[i].im)));
        }
        if (largest < 1e-17) break;
    }
    double rho = 0.0;
    for (int i = 0; i < n; i++) rho = fmax(rho, hypot(1.0 + z[i].re, z[i].im));
    return rho;
}

/* ------------------------------------------------------------ the observer */

/* eso.bandwidth_gains: (3 w0, 3 w0^2, w0^3). */
static void bandwidth_gains(double w, double g[3]) {
    g[0] = 3.0 * w;
    g[1] = 3.0 * w * w;
    g[2] = w * w * w;
}

/* eso.continuous_matrices: A 3x3 and B 3x2 of z' = A z + B (y, v). */
static void continuous_matrices(const double g[3], double a[3][3], double b[3][2]) {
    const double av[3][3] = {{-g[0], 1.0, 0.0}, {-g[1], 0.0, 1.0}, {-g[2], 0.0, 0.0}};
    const double bv[3][2] = {{g[0], 0.0}, {g[1], 1.0}, {g[2], 0.0}};
    memcpy(a, av, sizeof av);
    memcpy(b, bv, sizeof bv);
}

/* 1 - exp(-x) sum_(j <= k) x^j / j!, without cancellation for small x (the positive
 * series exp(-x) sum_(j > k) x^j / j! there). */
static double exp_tail(int k, double x) {
    double term = 1.0, sum = 0.0;
    if (x >= 1.0) {
        for (int j = 0; j <= k; j++) sum += term, term *= x / (j + 1);
        return 1.0 - exp(-x) * sum;
    }
    for (int j = 1; j <= k + 1; j++) term *= x / j;
    for (int j = k + 2; j < 60 && term > 1e-30 * sum; j++) sum += term, term *= x / j;
    return exp(-x) * sum;
}

/* The zero-order hold of the bandwidth-form observer in closed form (Python: scipy's
 * expm of [[A, B], [0, 0]] h). A = -w0 I + N with N nilpotent (the triple pole), so
 * Ad = exp(-x) (I + h N + h^2 N^2 / 2) and Bd = sum_k N^k B phi_k with
 * phi_k = int_0^h exp(-w0 s) s^k / k! ds = exp_tail(k, x) / w0^(k + 1), x = w0 h. */
static void zoh_bandwidth(double w, const double g[3], double h, double ad[3][3],
                          double bd[3][2]) {
    const double n[3][3] = {{w - g[0], 1.0, 0.0}, {-g[1], w, 1.0}, {-g[2], 0.0, w}};
    const double b[3][2] = {{g[0], 0.0}, {g[1], 1.0}, {g[2], 0.0}};
    double n2[3][3], nb[3][2], n2b[3][2], x = w * h, decay = exp(-x);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) n2[i][j] = n[i][0] * n[0][j] + n[i][1] * n[1][j] + n[i][2] * n[2][j];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 2; j++) {
            nb[i][j] = n[i][0] * b[0][j] + n[i][1] * b[1][j] + n[i][2] * b[2][j];
            n2b[i][j] = n2[i][0] * b[0][j] + n2[i][1] * b[1][j] + n2[i][2] * b[2][j];
        }
    const double phi0 = exp_tail(0, x) / w, phi1 = exp_tail(1, x) / (w * w);
    const double phi2 = exp_tail(2, x) / (w * w * w);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            ad[i][j] = decay * ((i == j ? 1.0 : 0.0) + h * n[i][j] + 0.5 * h * h * n2[i][j]);
        for (int j = 0; j < 2; j++) bd[i][j] = phi0 * b[i][j] + phi1 * nb[i][j] + phi2 * n2b[i][j];
    }
}

/* eso.discretize + eso._flat_matrices: Ad row by row, then Bd row by row. */
static void discretize(double w, const double g[3], double h, int zoh, double flat[15]) {
    double a[3][3], b[3][2], ad[3][3], bd[3][2];
    continuous_matrices(g, a, b);
    if (!zoh) { /* Ad = I + h A, Bd = h B */
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) ad[i][j] = (i == j ? 1.0 : 0.0) + h * a[i][j];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 2; j++) bd[i][j] = h * b[i][j];
    } else {
        zoh_bandwidth(w, g, h, ad, bd);
    }
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) flat[3 * i + j] = ad[i][j];
        for (int j = 0; j < 2; j++) flat[9 + 2 * i + j] = bd[i][j];
    }
}

/* eso._advance: Ad z + Bd (y, v), each row summed left to right. */
static void advance(double z[3], double y, double v, const double m[15]) {
    double z1 = z[0], z2 = z[1], z3 = z[2];
    z[0] = m[0] * z1 + m[1] * z2 + m[2] * z3 + m[9] * y + m[10] * v;
    z[1] = m[3] * z1 + m[4] * z2 + m[5] * z3 + m[11] * y + m[12] * v;
    z[2] = m[6] * z1 + m[7] * z2 + m[8] * z3 + m[13] * y + m[14] * v;
}

/* linear_model.sampled_closed_loop: Phi_cl of one joint, 2 x 2 (no observer) or 5 x 5. */
static int closed_loop(double K, double k, const double *m, double h,
                       double out[HHA_CTRL_MAX_N][HHA_CTRL_MAX_N]) {
    const double gamma[2] = {0.5 * h * h, h}, fx[2] = {-K * k, -(K + k)};
    const double phi[2][2] = {{1.0, h}, {0.0, 1.0}};
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) out[i][j] = phi[i][j] + gamma[i] * fx[j];
    if (m == NULL) return 2;
    for (int i = 0; i < 2; i++) { /* gamma @ fz, fz = (0, 0, -1) */
        out[i][2] = gamma[i] * 0.0, out[i][3] = gamma[i] * 0.0, out[i][4] = gamma[i] * -1.0;
    }
    for (int i = 0; i < 3; i++) {
        const double by = m[9 + 2 * i], bv = m[10 + 2 * i];
        out[2 + i][0] = by * 1.0 + bv * fx[0];
        out[2 + i][1] = by * 0.0 + bv * fx[1];
        for (int j = 0; j < 3; j++)
            out[2 + i][2 + j] = m[3 * i + j] + bv * (j == 2 ? -1.0 : 0.0);
    }
    return 5;
}

/* --------------------------------------------------------- the fuzzy scheduler */

/* fuzzy.hot_path.InputGrid.of of an input with 7 sets on `universe`. */
static hha_fuzzy_grid uniform_grid(const double universe[2]) {
    double lo = universe[0], hi = universe[1];
    double step = (hi - lo) / (HHA_CTRL_N_IN - 1);
    return (hha_fuzzy_grid){lo, hi, 1.0 / step, HHA_CTRL_N_IN - 2};
}

/* fuzzy.reading_output (neighbour_sets / equal_sets) with config's fuzzy_scale applied
 * (its _set_fuzzy_scale: every foot, peak and universe end times the scale). */
static void preset_sets(int reading, int shape, double scale, double sets[][3], double u[2]) {
    const double *p = hha_ctrl_reading_peaks[reading - 1];
    const double lo = hha_ctrl_reading_universe[reading - 1][0];
    const double hi = hha_ctrl_reading_universe[reading - 1][1];
    const int n = HHA_CTRL_N_OUT;
    double w = 0.0;
    for (int i = 0; i + 1 < n; i++) w = (i == 0 || p[i + 1] - p[i] > w) ? p[i + 1] - p[i] : w;
    for (int i = 0; i < n; i++) {
        if (shape == HHA_CTRL_NEIGHBOUR) {
            sets[i][0] = i > 0 ? p[i - 1] : lo;
            sets[i][1] = p[i];
            sets[i][2] = i + 1 < n ? p[i + 1] : hi;
        } else {
            sets[i][0] = p[i] - w, sets[i][1] = p[i], sets[i][2] = p[i] + w;
        }
        for (int k = 0; k < 3; k++) sets[i][k] = sets[i][k] * scale;
    }
    u[0] = lo * scale, u[1] = hi * scale;
}

/* fuzzy.exact.PartitionCentroid.build and of_sets: 1 if the sets partition the universe. */
static int partition_centroid(double s[][3], const double u[2], hha_fuzzy *f) {
    const int n = HHA_CTRL_N_OUT;
    for (int k = 1; k < n; k++)
        if (!(s[k][0] == s[k - 1][1] && s[k - 1][2] == s[k][1])) return 0;
    if (!(s[0][0] >= u[0] && s[n - 1][2] <= u[1])) return 0;
    f->kind = HHA_FUZZY_PARTITION;
    for (int k = 0; k < n; k++) {
        double a = s[k][0], b = s[k][1], c = s[k][2], l1 = b - a, l2 = c - b;
        f->width[k] = l1 + l2;
        f->p_coef[k] = a * l1 + b * l2 + l2 * l2;
        f->q_coef[k] = l1 * l1 - l2 * l2;
    }
    for (int k = 0; k + 1 < n; k++) {
        double g = s[k + 1][1] - s[k][1];
        f->gap[k] = g;
        f->gap_moment[k] = (s[k][1] + 0.5 * g) * g;
    }
    return 1;
}

/* fuzzy.exact.TranslateCentroid.build and __post_init__: 1 if the sets are translates of
 * one triangle. */
static int translate_centroid(double s[][3], const double u[2], hha_fuzzy *f) {
    const int n = HHA_CTRL_N_OUT;
    double lo = u[0], hi = u[1], wl = s[0][1] - s[0][0], wr = s[0][2] - s[0][1];
    double largest = hi - lo;
    for (int k = 0; k < n; k++)
        for (int i = 0; i < 3; i++) largest = fmax(largest, fabs(s[k][i]));
    double tol = 1e-14 * largest;
    for (int k = 0; k < n; k++) {
        if (!(fabs(s[k][1] - s[k][0] - wl) <= tol && fabs(s[k][2] - s[k][1] - wr) <= tol)) return 0;
        if (k > 0 && !(s[k - 1][1] < s[k][1])) return 0;
    }
    if (!(wl > 0.0 && wr > 0.0)) return 0;
    f->kind = HHA_FUZZY_TRANSLATE;
    for (int k = 0; k < n; k++) f->peaks[k] = s[k][1];
    f->wl = wl, f->wr = wr, f->inv_sum = 1.0 / (wl + wr), f->x_share = wr / (wl + wr);
    f->lo = lo, f->hi = hi, f->inv_wl = 1.0 / wl, f->inv_wr = 1.0 / wr;
    return 1;
}

/* FuzzyScheduler(FuzzySchedulerConfig.from_reading(...))'s exact hot path, as
 * hha_ctrl/fuzzy/compiled.py's fuzzy_spec fills it. */
static int fuzzy_setup(const hha_controller_params *p, hha_fuzzy *f, char *why, size_t n) {
    if (p->fuzzy_defuzzification == HHA_CTRL_DISCRETIZED) {
        say(why, n, "fuzzy_defuzzification = 2 (discretized) is not available in the C "
                    "controller: only 1 = exact is (the discretized centroid runs in Python)");
        return HHA_CTRL_ERROR;
    }
    double scale = p->fuzzy_scale;
    if (!(isfinite(scale) && scale > 0.0)) {
        say(why, n, "fuzzy_scale: overrides.fuzzy_scale must be a finite number > 0, got %s",
            repr(scale).s);
        return HHA_CTRL_ERROR;
    }
    if (!(scale >= 1e-6 && scale <= 1e6)) {
        say(why, n, "fuzzy_scale = %s is not allowed in the C controller: it must be in "
                    "[1e-06, 1e+06]", repr(scale).s);
        return HHA_CTRL_ERROR;
    }
    double sets[HHA_CTRL_N_OUT][3], u[2];
    memset(f, 0, sizeof *f);
    f->e = uniform_grid(hha_ctrl_error_universe);
    f->r = uniform_grid(hha_ctrl_rate_universe);
    f->n_terms = HHA_CTRL_N_OUT;
    for (int j = 0; j < HHA_CTRL_N_IN; j++)
        for (int i = 0; i < HHA_CTRL_N_IN; i++) f->rules[j][i] = hha_ctrl_rules[j][i];
    preset_sets(p->fuzzy_reading, p->fuzzy_shape, scale, sets, u);
    if (partition_centroid(sets, u, f) || translate_centroid(sets, u, f)) return HHA_CTRL_OK;
    say(why, n, "the fuzzy output sets have no closed-form centroid in the C controller");
    return HHA_CTRL_ERROR;
}

/* ---------------------------------------------------------------- validation */

/* fmu/controller_slave.py's parameter_problem. */
static int parameter_problem(const hha_controller_params *p, char *why, size_t n) {
    const char *base = (const char *)p;
    for (int i = 0; i < hha_ctrl_n_params; i++) {
        const hha_ctrl_param *v = &hha_ctrl_params[i];
        if (v->type == 'I') {
            int x;
            memcpy(&x, base + v->offset, sizeof x);
            if (!(v->min <= x && x <= v->max)) {
                say(why, n, "%s = %d is not allowed: it must be an integer in %d..%d (%s)",
                    v->name, x, v->min, v->max, v->description);
                return HHA_CTRL_ERROR;
            }
        }
        if (v->type != 'R') continue;
        double x;
        memcpy(&x, base + v->offset, sizeof x);
        if (!isfinite(x) || (v->positive && x <= 0) || (v->low && x < 0.0)) {
            const char *bound = v->positive ? " > 0" : (v->low ? " >= 0" : "");
            say(why, n, "%s = %s %s is not allowed: it must be a finite number%s", v->name,
                repr(x).s, v->unit, bound);
            return HHA_CTRL_ERROR;
        }
    }
    return HHA_CTRL_OK;
}

/* EsoConfig.from_eso_bandwidth' gains and EsoConfig.__post_init__'s check of them. */
static int observer_gains(const hha_controller_params *p, double g[3][3], char *why, size_t n) {
    for (int j = 0; j < 3; j++) bandwidth_gains(p->eso_bandwidth[j], g[j]);
    for (int j = 0; j < 3; j++)
        for (int k = 0; k < 3; k++)
            if (!(isfinite(g[j][k]) && g[j][k] > 0.0)) {
                say(why, n, "EsoConfig.gains.beta%d of joint %d must be a finite number > 0 "
                            "(1/s^%d), got %s", k + 1, j + 1, k + 1, repr(g[j][k]).s);
                return HHA_CTRL_ERROR;
            }
    return HHA_CTRL_OK;
}

typedef struct {
    char s[160];
} long_text;

static long_text gains_text(const double g[3]) { /* the tuple's repr */
    long_text out;
    snprintf(out.s, sizeof out.s, "(%s, %s, %s)", repr(g[0]).s, repr(g[1]).s, repr(g[2]).s);
    return out;
}

static int is_close(double a, double b) { /* math.isclose(a, b, rel_tol=1e-9) */
    return a == b || fabs(a - b) <= 1e-9 * fmax(fabs(a), fabs(b));
}

/* eso.validate_observer: HHA_CTRL_OK, HHA_CTRL_WARNING (a continuous observer that is not
 * Hurwitz: the message in why) or HHA_CTRL_ERROR. */
static int validate_observer(const hha_controller *c, double g[3][3], char *why,
                             size_t n) {
    const double h = c->params.sample_period;
    const int euler = c->params.eso_discretization == HHA_CTRL_EULER;
    const char *name = euler ? "euler" : "zoh";
    int warned = 0;
    for (int j = 0; j < 3; j++) {
        const double *b = g[j];
        if (!(b[0] > 0 && b[1] > 0 && b[2] > 0 && b[0] * b[1] > b[2])) { /* is_hurwitz */
            if (!warned)
                say(why, n, "ESO joint %d: gains %s give an unstable continuous observer "
                            "(needs beta1 beta2 > beta3: %.6g <= %.6g); the estimate will "
                            "diverge", j + 1, gains_text(b).s, b[0] * b[1], b[2]);
            warned = 1;
            continue;
        }
        double a[HHA_CTRL_MAX_N][HHA_CTRL_MAX_N];
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++) a[r][k] = c->observer[j][3 * r + k];
        double rho = spectral_radius(3, a);
        if (rho >= 1.0) {
            double w = b[0] / 3.0;
            char what[200], limit[200] = "";
            if (is_close(b[1], 3 * w * w) && is_close(b[2], pow(w, 3)))
                snprintf(what, sizeof what, "bandwidth w0 = %s rad/s", g_format(w).s);
            else
                snprintf(what, sizeof what, "gains %s", gains_text(b).s);
            if (euler)
                snprintf(limit, sizeof limit, "; with euler the bandwidth must satisfy w0 h < 2, "
                         "i.e. w0 < %s rad/s", g_format(2 / h).s);
            say(why, n, "ESO joint %d: %s makes the %s observer unstable at step h = %s s "
                        "(discrete spectral radius %.4f >= 1)%s; use a smaller step, a lower "
                        "bandwidth or discretization='zoh'", j + 1, what, name,
                g_format(h).s, rho, limit);
            return HHA_CTRL_ERROR;
        }
    }
    return warned ? HHA_CTRL_WARNING : HHA_CTRL_OK;
}

/* controllers.validate_step's check of the linearized sampled closed loop. */
static int validate_loop(const hha_controller *c, int observed, char *why, size_t n) {
    static const char *const names[] = {"", "smc", "smc-eso", "fsmc-eso"};
    const hha_controller_params *p = &c->params;
    for (int j = 0; j < 3; j++) {
        double K = p->surface_gain[j], k = p->reaching_gain[j];
        double m[HHA_CTRL_MAX_N][HHA_CTRL_MAX_N];
        int size = closed_loop(K, k, observed ? c->observer[j] : NULL, p->sample_period, m);
        double rho = spectral_radius(size, m);
        if (rho >= 1.0) {
            say(why, n, "the %s controller cannot run at step h = %s s: joint %d's linearized "
                        "sampled closed loop is unstable (spectral radius %.4f >= 1 with K = %s "
                        "1/s, k = %s 1/s); use a smaller step", names[p->kind],
                g_format(p->sample_period).s, j + 1, rho, g_format(K).s, g_format(k).s);
            return HHA_CTRL_ERROR;
        }
    }
    return HHA_CTRL_OK;
}

/* ---------------------------------------------------------------------- init */

/* controller_slave.build_controller and SlidingModeController.__init__. */
int hha_controller_init(hha_controller *c, const hha_controller_params *p, char *why,
                        size_t why_size) {
    say(why, why_size, "%s", "");
    memset(c, 0, sizeof *c);
    c->params = *p;
    if (parameter_problem(p, why, why_size)) return HHA_CTRL_ERROR;
    double g[3][3];
    if (observer_gains(p, g, why, why_size)) return HHA_CTRL_ERROR;
    if (p->kind == HHA_CTRL_FSMC_ESO && fuzzy_setup(p, &c->fuzzy, why, why_size))
        return HHA_CTRL_ERROR;
    const double *fixed = p->kind == HHA_CTRL_SMC ? p->switching_gain_smc : p->switching_gain_smc_eso;
    for (int j = 0; j < 3; j++) c->lambda_fixed[j] = fixed[j];
    if (p->nominal_model == HHA_CTRL_HHA_ARM) {
        double coefficients[HHA_N_COEFF];
        hha_ctrl_arm_coefficients(p->nominal_mass_scale, p->nominal_payload_mass, coefficients);
        hha_plant_set(&c->arm, coefficients, hha_ctrl_arm_gain, hha_ctrl_arm_lo, hha_ctrl_arm_hi);
    }
    const int observed = p->kind != HHA_CTRL_SMC;
    for (int j = 0; j < 3; j++)
        discretize(p->eso_bandwidth[j], g[j], p->sample_period,
                   p->eso_discretization == HHA_CTRL_ZOH, c->observer[j]);
    int status = observed ? validate_observer(c, g, why, why_size) : HHA_CTRL_OK;
    if (status == HHA_CTRL_OK) status = validate_loop(c, observed, why, why_size);
    return status;
}

void hha_controller_set_observer_matrices(hha_controller *c, const double *m) {
    memcpy(c->observer, m, sizeof c->observer);
}

/* HHAController._compute's check of the communication step size: a whole multiple n >= 1
 * of sample_period, to 1e-9 relative (controller_slave.samples_in_step; nearbyint rounds
 * half to even in the default rounding mode, as Python's round). */
int hha_controller_check_step_size(const hha_controller *c, double h, char *why,
                                   size_t why_size) {
    const double period = c->params.sample_period, r = h / period;
    const double n = isfinite(r) && r < 2147483648.0 ? nearbyint(r) : 0.0;
    if (!(n >= 1.0 && fabs(h - n * period) <= 1e-9 * n * period)) {
        say(why, why_size, "communicationStepSize = %s s is not a whole multiple of "
            "sample_period = %s s", repr(h).s, repr(period).s);
        return HHA_CTRL_ERROR;
    }
    return HHA_CTRL_OK;
}

/* ---------------------------------------------------------------------- step */

/* sliding.switching_function: sgn(S) (sgn(0) = 0) or sat(S / phi). */
static double switching_function(double s, double phi) {
    if (phi > 0.0) {
        double x = s / phi;
        return x > 1.0 ? 1.0 : (x < -1.0 ? -1.0 : x);
    }
    return s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0);
}

/* trajectory.paper_trajectory().evaluate(t): SinusoidalTrajectory.evaluate. */
static void paper_trajectory(double t, double qd[3], double vd[3], double ad[3]) {
    static const double offset[3] = {0.25, 0.15, 0.09}, amplitude[3] = {-0.05, 0.05, 0.03};
    const double w = 3.141592653589793, phase[3] = {0.0, 0.0, 3.141592653589793 / 2};
    const double w2 = w * w;
    double s = 0.0, co = 0.0;
    for (int i = 0; i < 3; i++) {
        if (i == 0 || phase[i] != phase[i - 1]) /* joints 1 and 2: one argument, one sincos */
            s = sin(w * t + phase[i]), co = cos(w * t + phase[i]);
        qd[i] = offset[i] + amplitude[i] * s;
        vd[i] = amplitude[i] * w * co;
        ad[i] = -amplitude[i] * w2 * s;
    }
}

/* The finiteness check of HHAController._compute, in its order of names. */
static int input_problem(const hha_controller *c, const double q[3], const double dq[3],
                         const double *trajectory, char *why, size_t n) {
    static const char *const names[] = {"q", "dq", "qd", "dqd", "ddqd"};
    const int count = c->params.use_trajectory_inputs ? 15 : 6;
    if (count == 15 && trajectory == NULL) {
        say(why, n, "use_trajectory_inputs is set, but no qd, dqd, ddqd were given");
        return HHA_CTRL_ERROR;
    }
    for (int i = 0; i < count; i++) {
        double x = i < 3 ? q[i] : (i < 6 ? dq[i - 3] : trajectory[i - 6]);
        if (!isfinite(x)) {
            say(why, n, "input %s%d = %s is not a finite number", names[i / 3], i % 3 + 1,
                repr(x).s);
            return HHA_CTRL_ERROR;
        }
    }
    return HHA_CTRL_OK;
}

/* nominal.measurement_problem (check_in_stroke's message) for the arm model. */
static int measurement_problem(const hha_controller *c, const double q[3], char *why, size_t n) {
    if (c->params.nominal_model != HHA_CTRL_HHA_ARM) return HHA_CTRL_OK;
    for (int j = 0; j < 3; j++)
        if (!(c->arm.lo[j] <= q[j] && q[j] <= c->arm.hi[j])) {
            say(why, n, "nominal arm model: q%d = %s m is outside the stroke range [%s, %s] m "
                        "of slip tube S%d", j + 1, repr(q[j]).s, repr(c->arm.lo[j]).s,
                repr(c->arm.hi[j]).s, j + 1);
            return HHA_CTRL_HELD;
        }
    return HHA_CTRL_OK;
}

/* The thrust of the nominal model: MassDamperLoad.inverse_dynamics or the arm's
 * inverse_dynamics_of (hha_inverse_dynamics). Where hha_inverse_dynamics hands the call
 * back (a floating-point exception: with q inside the strokes, an overflow from a huge
 * dq or a), Python's float arithmetic goes on to an inf or NaN thrust: so does this, with
 * hha_inverse_dynamics' own sums, and thrust_problem refuses it as Python does. */
static void nominal_thrust(hha_controller *c, const double q[3], const double dq[3],
                           const double a[3], double tau[3]) {
    const hha_controller_params *p = &c->params;
    c->terms.valid = 0;
    if (p->nominal_model == HHA_CTRL_MASS_DAMPER_LOAD) {
        for (int i = 0; i < 3; i++)
            tau[i] = p->nominal_mass[i] * a[i] + p->nominal_damping[i] * dq[i] + p->nominal_load[i];
        return;
    }
    const double in[9] = {q[0], q[1], q[2], dq[0], dq[1], dq[2], a[0], a[1], a[2]};
    if (hha_inverse_dynamics_terms(&c->arm, in, tau, &c->terms) == HHA_ID_OK) return;
    double t[12];
    hha_dynamics_terms(q[0], q[1], q[2], dq[0], dq[1], dq[2], c->arm.c, c->arm.k, t);
    const double m[3][3] = {{t[0], t[1], t[2]}, {t[1], t[3], t[4]}, {t[2], t[4], t[5]}};
    for (int j = 0; j < 3; j++)
        tau[j] = m[j][0] * a[0] + m[j][1] * a[1] + m[j][2] * a[2] + t[6 + j] + t[9 + j];
}

static int thrust_problem(const double tau[3], char *why, size_t n) {
    if (isfinite(tau[0]) && isfinite(tau[1]) && isfinite(tau[2])) return HHA_CTRL_OK;
    say(why, n, "the thrust is not finite: tau = (%s, %s, %s) N", repr(tau[0]).s,
        repr(tau[1]).s, repr(tau[2]).s);
    return HHA_CTRL_ERROR;
}

/* HHAController._compute with SlidingModeController.step. */
int hha_controller_step(hha_controller *c, double t, const double q[3], const double dq[3],
                        const double *trajectory, hha_controller_output *out, char *why,
                        size_t why_size) {
    const hha_controller_params *p = &c->params;
    if (why != NULL && why_size > 0) why[0] = '\0'; /* say's "" without vsnprintf's cost */
    if (input_problem(c, q, dq, trajectory, why, why_size)) return HHA_CTRL_ERROR;
    if (measurement_problem(c, q, why, why_size)) {
        c->state.last.held_steps += 1;
        *out = c->state.last;
        return HHA_CTRL_HELD;
    }
    double qd[3], vd[3], ad[3], e[3], de[3], s[3], lam[3], a[3], tau[3], z[3][3];
    if (p->use_trajectory_inputs)
        for (int i = 0; i < 3; i++)
            qd[i] = trajectory[i], vd[i] = trajectory[3 + i], ad[i] = trajectory[6 + i];
    else
        paper_trajectory(t, qd, vd, ad);
    for (int i = 0; i < 3; i++) {
        e[i] = qd[i] - q[i];
        de[i] = vd[i] - dq[i];
        s[i] = de[i] + p->surface_gain[i] * e[i];
    }
    if (p->kind == HHA_CTRL_FSMC_ESO) {
        const double in[6] = {e[0], e[1], e[2], de[0], de[1], de[2]};
        if (hha_fuzzy_lambda3(&c->fuzzy, in, lam) != HHA_FUZZY_OK) {
            say(why, why_size, "fuzzy scheduler: no rule fired for e = %s m, e' = %s m/s",
                repr(e[0]).s, repr(de[0]).s);
            return HHA_CTRL_ERROR;
        }
    } else {
        memcpy(lam, c->lambda_fixed, sizeof lam);
    }
    const int observed = p->kind != HHA_CTRL_SMC;
    memcpy(z, c->state.z, sizeof z);
    if (observed && !c->state.observer_started) /* ExtendedStateObserver.reset(q, dq) */
        for (int i = 0; i < 3; i++) z[i][0] = q[i], z[i][1] = dq[i], z[i][2] = 0.0;
    for (int i = 0; i < 3; i++) {
        double z3 = observed ? z[i][2] : 0.0;
        a[i] = ad[i] + p->surface_gain[i] * de[i] + lam[i] * switching_function(s[i], p->boundary_layer) +
               p->reaching_gain[i] * s[i] - z3;
    }
    nominal_thrust(c, q, dq, a, tau);
    if (thrust_problem(tau, why, why_size)) return HHA_CTRL_ERROR;
    hha_controller_output o;
    memset(&o, 0, sizeof o); /* the padding after held_steps too: the FMU state's bytes */
    for (int i = 0; i < 3; i++) {
        o.tau[i] = tau[i], o.S[i] = s[i], o.lambda[i] = lam[i], o.e[i] = e[i];
        o.qref[i] = qd[i], o.de[i] = de[i];
        o.z1[i] = observed ? z[i][0] : NAN;
        o.z2[i] = observed ? z[i][1] : NAN;
        o.z3[i] = observed ? z[i][2] : 0.0;
    }
    o.held_steps = c->state.last.held_steps;
    if (observed) {
        for (int i = 0; i < 3; i++) advance(z[i], q[i], a[i], c->observer[i]);
        memcpy(c->state.z, z, sizeof z);
        c->state.observer_started = 1;
    }
    memcpy(&c->state.last, &o, sizeof o); /* with its (zero) padding, unlike an assignment */
    *out = o;
    return HHA_CTRL_OK;
}
