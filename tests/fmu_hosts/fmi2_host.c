/*
 * A minimal FMI 2.0 co-simulation master in C, with no knowledge of Python.
 *
 * Usage: fmi2_host FMU_DIR STOP_TIME STEP_SIZE TAU1 TAU2 TAU3 [--bad-inputs | --thrusts FILE]
 *
 * FMU_DIR is an extracted FMU with variables tau1..tau3 (inputs, N) and
 * q1..q3, dq1..dq3, D1..D3 (outputs). The master reads the value references and
 * the GUID from FMU_DIR/modelDescription.xml, loads the binary of its own platform
 * (FMU_DIR/binaries/linux64/<modelIdentifier>.so, binaries/win64/<...>.dll: see
 * fmi2_platform.h), instantiates, initializes, steps from 0 to STOP_TIME at
 * t = n * STEP_SIZE with constant thrust (N), prints the outputs as "RESULT name=value"
 * lines (%.17g, exact for doubles), terminates and frees. Log messages are printed as
 * "LOG status=<s> category=<c>: <message>".
 * With --bad-inputs, before the run it first tries NaN and infinite thrust, a zero
 * and a negative step and a thrust that drives q1 out of its stroke, printing
 * "CASE name status=<s> lastSuccessfulTime=<t> unchanged=<0|1>" for each.
 * With --thrusts FILE the thrust of step n is line n of FILE instead (three doubles as the
 * 16 hex digits of their IEEE 754 bits, exact on every C runtime; TAU1..TAU3 unused), and
 * before each step and after the last one it prints "ROW t q1 q2 q3 dq1 dq2 dq3" (%.17g).
 * Exit code 0 only if every call behaved as an FMI master expects.
 */
#include "fmi2_platform.h"
#include "fmi2_host_common.h"

#include <math.h>
#include <stdint.h>

static struct {
    FMI2_HOST_FUNCTIONS
    fmi2GetRealStatusTYPE getRealStatus;
} fmi;

static int value_reference(const char *xml, const char *variable, fmi2ValueReference *vr) {
    char key[160], value[32];
    snprintf(key, sizeof key, "<ScalarVariable name=\"%s\"", variable);
    const char *element = strstr(xml, key);
    if (!element || !attribute(element, "valueReference", value, sizeof value)) {
        fprintf(stderr, "variable %s not found in modelDescription.xml\n", variable);
        return 0;
    }
    *vr = (fmi2ValueReference)strtoul(value, NULL, 10);
    return 1;
}

static void *symbol(void *library, const char *name) {
    void *f = library_symbol(library, name);
    if (!f) fprintf(stderr, "missing FMI function %s\n", name);
    return f;
}

/* Read the next line of `file`: three doubles as hex bit patterns; 0 at the end. */
static int read_thrust(FILE *file, double tau[3]) {
    for (int i = 0; i < 3; i++) {
        unsigned long long bits;
        if (fscanf(file, "%llx", &bits) != 1) return 0;
        uint64_t word = (uint64_t)bits;
        memcpy(&tau[i], &word, sizeof tau[i]);
    }
    return 1;
}

static void print_row(double t, const double out[9]) {
    printf("ROW %.17g", t);
    for (int i = 0; i < 6; i++) printf(" %.17g", out[i]);
    printf("\n");
}

static const char *OUTPUT_NAMES[9] = {"q1", "q2", "q3", "dq1", "dq2", "dq3", "D1", "D2", "D3"};

int main(int argc, char **argv) {
    if (argc < 7) {
        fprintf(stderr, "usage: %s FMU_DIR STOP_TIME STEP_SIZE TAU1 TAU2 TAU3 "
                "[--bad-inputs | --thrusts FILE]\n", argv[0]);
        return 2;
    }
    const char *fmu_dir = argv[1];
    const double stop_time = atof(argv[2]), step = atof(argv[3]);
    double tau[3] = {atof(argv[4]), atof(argv[5]), atof(argv[6])};
    const int bad_inputs = argc > 7 && strcmp(argv[7], "--bad-inputs") == 0;
    FILE *thrusts = NULL;
    if (argc > 8 && strcmp(argv[7], "--thrusts") == 0 && !(thrusts = fopen(argv[8], "r"))) {
        perror(argv[8]);
        return 2;
    }

    char path[PATH_MAX + 256], dir[PATH_MAX];
    if (!absolute_path(fmu_dir, dir)) {
        perror(fmu_dir);
        return 2;
    }
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    char *xml = read_file(path);
    if (!xml) {
        perror(path);
        return 2;
    }
    char guid[128], identifier[128];
    const char *cosim = strstr(xml, "<CoSimulation");
    if (!attribute(strstr(xml, "<fmiModelDescription"), "guid", guid, sizeof guid) || !cosim ||
        !attribute(cosim, "modelIdentifier", identifier, sizeof identifier)) {
        fprintf(stderr, "no guid or CoSimulation/modelIdentifier in %s\n", path);
        return 2;
    }
    fmi2ValueReference vr_tau[3], vr_out[9];
    const char *tau_names[3] = {"tau1", "tau2", "tau3"};
    for (int i = 0; i < 3; i++)
        if (!value_reference(xml, tau_names[i], &vr_tau[i])) return 2;
    for (int i = 0; i < 9; i++)
        if (!value_reference(xml, OUTPUT_NAMES[i], &vr_out[i])) return 2;
    free(xml);

    snprintf(path, sizeof path, "%s/binaries/" FMI2_PLATFORM "/%s" FMI2_SUFFIX, dir, identifier);
    void *library = library_open(path);
    if (!library) {
        fprintf(stderr, "cannot load %s: %s\n", path, library_error());
        return 3;
    }
    if (!(fmi.instantiate = (fmi2InstantiateTYPE)symbol(library, "fmi2Instantiate")) ||
        !(fmi.freeInstance = (fmi2FreeInstanceTYPE)symbol(library, "fmi2FreeInstance")) ||
        !(fmi.setupExperiment = (fmi2SetupExperimentTYPE)symbol(library, "fmi2SetupExperiment")) ||
        !(fmi.enterInitializationMode =
              (fmi2ComponentTYPE)symbol(library, "fmi2EnterInitializationMode")) ||
        !(fmi.exitInitializationMode =
              (fmi2ComponentTYPE)symbol(library, "fmi2ExitInitializationMode")) ||
        !(fmi.terminate = (fmi2ComponentTYPE)symbol(library, "fmi2Terminate")) ||
        !(fmi.getReal = (fmi2GetSetRealTYPE)symbol(library, "fmi2GetReal")) ||
        !(fmi.setReal = (fmi2GetSetRealTYPE)symbol(library, "fmi2SetReal")) ||
        !(fmi.doStep = (fmi2DoStepTYPE)symbol(library, "fmi2DoStep")) ||
        !(fmi.getRealStatus = (fmi2GetRealStatusTYPE)symbol(library, "fmi2GetRealStatus")))
        return 3;

    char resources[3 * PATH_MAX + 32];
    resources_uri(dir, resources, sizeof resources);

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi.instantiate("c_host", fmi2CoSimulation, guid, resources, &callbacks, 0, 1);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        return 4;
    }
    int failed = 0;
    failed |= fmi.setupExperiment(c, 0, 0.0, 0.0, 1, stop_time) != fmi2OK;
    failed |= fmi.enterInitializationMode(c) != fmi2OK;
    failed |= fmi.exitInitializationMode(c) != fmi2OK;

    double before[9], after[9];
    failed |= fmi.getReal(c, vr_out, 9, before) != fmi2OK;
    if (bad_inputs && !failed) {
        struct { const char *name; double tau1; double h; } cases[] = {
            {"nan_thrust", NAN, step},       {"inf_thrust", INFINITY, step},
            {"zero_step", tau[0], 0.0},      {"negative_step", tau[0], -step},
            {"leaves_stroke", 1e7, step},
        };
        for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
            double bad_tau[3] = {cases[k].tau1, tau[1], tau[2]};
            double last = NAN;
            failed |= fmi.setReal(c, vr_tau, 3, bad_tau) != fmi2OK;
            fmi2Status status = fmi.doStep(c, 0.0, cases[k].h, 1);
            if (status == fmi2Discard) fmi.getRealStatus(c, fmi2LastSuccessfulTime, &last);
            failed |= fmi.getReal(c, vr_out, 9, after) != fmi2OK;
            printf("CASE %s status=%d lastSuccessfulTime=%.17g unchanged=%d\n", cases[k].name,
                   (int)status, last, memcmp(before, after, sizeof before) == 0);
        }
    }
    long steps = lround(stop_time / step);
    for (long k = 0; k < steps && !failed; k++) {
        if (thrusts) {
            failed |= fmi.getReal(c, vr_out, 9, after) != fmi2OK;
            print_row((double)k * step, after);
            if (!read_thrust(thrusts, tau)) {
                fprintf(stderr, "%s has no thrust for step %ld\n", argv[8], k);
                failed = 1;
                break;
            }
        }
        failed |= fmi.setReal(c, vr_tau, 3, tau) != fmi2OK;
        fmi2Status status = fmi.doStep(c, (double)k * step, step, 1);
        if (status != fmi2OK) {
            fprintf(stderr, "fmi2DoStep at t = %.17g s returned %d\n", (double)k * step, status);
            failed = 1;
        }
    }
    failed |= fmi.getReal(c, vr_out, 9, after) != fmi2OK;
    if (thrusts) {
        print_row((double)steps * step, after);
        fclose(thrusts);
    }
    printf("RESULT time=%.17g\n", (double)steps * step);
    for (int i = 0; i < 9; i++) printf("RESULT %s=%.17g\n", OUTPUT_NAMES[i], after[i]);
    failed |= fmi.terminate(c) != fmi2OK;
    fmi.freeInstance(c);
    library_close(library);
    return failed ? 1 : 0;
}
