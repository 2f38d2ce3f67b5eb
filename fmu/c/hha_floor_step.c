/* The empty plant of the native floor FMU (HHA_native_floor): the hha_step.h interface
 * with no physics, linked with the same FMI plumbing (hha_fmi2.c) and variables as
 * HHA_native. `hha bench` steps it to measure what the FMI calls cost before the plant's
 * own work: a step leaves the state as it is and the outputs D at zero. */
#include <string.h>

#include "hha_step.h"

void hha_plant_set(hha_plant *p, const double *c, double gain, const double *lo,
                   const double *hi) {
    memset(p, 0, sizeof *p);
    (void)c, (void)gain, (void)lo, (void)hi;
}

size_t hha_plant_size(void) { return sizeof(hha_plant); }

void hha_disturbance(double gain, const double x[6], double d[3]) {
    (void)gain, (void)x;
    d[0] = d[1] = d[2] = 0.0;
}

int hha_step(const hha_plant *p, double t, double h, int substeps, const double tau[3],
             double x[6], double d[3], hha_failure *why) {
    (void)p, (void)t, (void)h, (void)substeps, (void)tau, (void)x, (void)why;
    if (d) d[0] = d[1] = d[2] = 0.0;
    return HHA_STEP_OK;
}
