/*
 * A minimal FMI 2.0 co-simulation master in C for a closed loop of two FMUs, with no
 * knowledge of Python: the controller FMU (HHAController) and a plant FMU (HHA or
 * MassDamper3).
 *
 * Usage: fmi2_loop CONTROLLER_DIR PLANT_DIR STOP_TIME STEP_SIZE [--roundtrip]
 *                  [NAME=INTEGER ...]
 *
 * Each NAME=INTEGER sets an Integer parameter of the controller (e.g. kind=1,
 * fuzzy_reading=2) before its initialization. With --roundtrip, halfway through the run
 * each FMU's state is got, serialized, deserialized, set back and every copy freed (the
 * rows stay the same: a check of the state functions' memory under ASan and valgrind).
 * Both directories are extracted FMUs. Per step at t = n * STEP_SIZE, Gauss-Seidel,
 * controller first (as hha simulate and hha simulate --ssp): get the plant's q1..q3,
 * dq1..dq3, set them as the controller's inputs, step the controller, get its tau1..tau3,
 * set them as the plant's inputs, step the plant. Prints one line per communication point,
 * "ROW t q1 q2 q3 tau1 tau2 tau3 lambda1 lambda2 lambda3" (%.17g, exact for doubles); the
 * last point's row comes from a controller step only. Log messages are printed as
 * "LOG <instance> status=<s>: <message>". Exit code 0 only if every call returned fmi2OK.
 * Each FMU's binary is the one for the master's own platform (binaries/linux64/<id>.so,
 * binaries/win64/<id>.dll: see fmi2_platform.h).
 */
#include "fmi2_platform.h"
#include "fmi2_host_common.h"

#include <math.h>

/* The FMU state functions, which only this master calls. */
typedef void *fmi2FMUstate;
typedef fmi2Status (*fmi2StatePointerTYPE)(fmi2Component, fmi2FMUstate *); /* get, free */
typedef fmi2Status (*fmi2SetFMUstateTYPE)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*fmi2StateSizeTYPE)(fmi2Component, fmi2FMUstate, size_t *);
typedef fmi2Status (*fmi2SerializeTYPE)(fmi2Component, fmi2FMUstate, char[], size_t);
typedef fmi2Status (*fmi2DeSerializeTYPE)(fmi2Component, const char[], size_t, fmi2FMUstate *);

/* One loaded FMU: its library, functions, instance and model description text. */
typedef struct {
    void *library;
    FMI2_HOST_FUNCTIONS
    fmi2SetIntegerTYPE setInteger;
    fmi2Component instance;
    char *xml;
} Fmu;

/* Value references of `count` variables named prefix1..prefix<count>. */
static int references(const Fmu *fmu, const char *prefix, int count, fmi2ValueReference *vr) {
    for (int i = 0; i < count; i++) {
        char key[160], value[32];
        snprintf(key, sizeof key, "<ScalarVariable name=\"%s%d\"", prefix, i + 1);
        if (!attribute(strstr(fmu->xml, key), "valueReference", value, sizeof value)) {
            fprintf(stderr, "variable %s%d not found\n", prefix, i + 1);
            return 0;
        }
        vr[i] = (fmi2ValueReference)strtoul(value, NULL, 10);
    }
    return 1;
}

static void *symbol(void *library, const char *name, int *missing) {
    void *f = library_symbol(library, name);
    if (!f) {
        fprintf(stderr, "missing FMI function %s\n", name);
        *missing = 1;
    }
    return f;
}

/* Load the FMU extracted in `fmu_dir` and instantiate it as `name`; 0 on failure. */
static int load(Fmu *fmu, const char *fmu_dir, const char *name, fmi2CallbackFunctions *cb) {
    char path[PATH_MAX + 256], dir[PATH_MAX], guid[128], identifier[128];
    if (!absolute_path(fmu_dir, dir)) return 0;
    snprintf(path, sizeof path, "%s/modelDescription.xml", dir);
    if (!(fmu->xml = read_file(path))) return 0;
    if (!attribute(strstr(fmu->xml, "<fmiModelDescription"), "guid", guid, sizeof guid) ||
        !attribute(strstr(fmu->xml, "<CoSimulation"), "modelIdentifier", identifier,
                   sizeof identifier))
        return 0;
    snprintf(path, sizeof path, "%s/binaries/" FMI2_PLATFORM "/%s" FMI2_SUFFIX, dir, identifier);
    if (!(fmu->library = library_open(path))) {
        fprintf(stderr, "cannot load %s: %s\n", path, library_error());
        return 0;
    }
    int missing = 0;
    void *lib = fmu->library;
    fmu->instantiate = (fmi2InstantiateTYPE)symbol(lib, "fmi2Instantiate", &missing);
    fmu->freeInstance = (fmi2FreeInstanceTYPE)symbol(lib, "fmi2FreeInstance", &missing);
    fmu->setupExperiment = (fmi2SetupExperimentTYPE)symbol(lib, "fmi2SetupExperiment", &missing);
    fmu->enterInitializationMode =
        (fmi2ComponentTYPE)symbol(lib, "fmi2EnterInitializationMode", &missing);
    fmu->exitInitializationMode =
        (fmi2ComponentTYPE)symbol(lib, "fmi2ExitInitializationMode", &missing);
    fmu->terminate = (fmi2ComponentTYPE)symbol(lib, "fmi2Terminate", &missing);
    fmu->getReal = (fmi2GetSetRealTYPE)symbol(lib, "fmi2GetReal", &missing);
    fmu->setReal = (fmi2GetSetRealTYPE)symbol(lib, "fmi2SetReal", &missing);
    fmu->doStep = (fmi2DoStepTYPE)symbol(lib, "fmi2DoStep", &missing);
    fmu->setInteger = (fmi2SetIntegerTYPE)symbol(lib, "fmi2SetInteger", &missing);
    if (missing) return 0;
    char resources[3 * PATH_MAX + 32];
    resources_uri(dir, resources, sizeof resources);
    fmu->instance = fmu->instantiate(name, fmi2CoSimulation, guid, resources, cb, 0, 1);
    return fmu->instance != NULL;
}

/* Set the Integer parameters given as NAME=VALUE; 0 on an unknown name or a refusal. */
static int set_integers(Fmu *fmu, int n, char **settings) {
    for (int i = 0; i < n; i++) {
        char name[128];
        const char *eq = strchr(settings[i], '=');
        if (!eq || (size_t)(eq - settings[i]) >= sizeof name) return 0;
        memcpy(name, settings[i], (size_t)(eq - settings[i]));
        name[eq - settings[i]] = '\0';
        char key[160], value[32];
        snprintf(key, sizeof key, "<ScalarVariable name=\"%s\"", name);
        if (!attribute(strstr(fmu->xml, key), "valueReference", value, sizeof value)) return 0;
        const fmi2ValueReference vr = (fmi2ValueReference)strtoul(value, NULL, 10);
        const int x = atoi(eq + 1);
        if (fmu->setInteger(fmu->instance, &vr, 1, &x) != fmi2OK) return 0;
    }
    return 1;
}

/* Get the FMU's state, serialize, deserialize and set it back, freeing every copy. */
static int state_roundtrip(const Fmu *fmu) {
    int missing = 0;
    void *lib = fmu->library;
    fmi2StatePointerTYPE get = (fmi2StatePointerTYPE)symbol(lib, "fmi2GetFMUstate", &missing);
    fmi2StatePointerTYPE release =
        (fmi2StatePointerTYPE)symbol(lib, "fmi2FreeFMUstate", &missing);
    fmi2SetFMUstateTYPE set = (fmi2SetFMUstateTYPE)symbol(lib, "fmi2SetFMUstate", &missing);
    fmi2StateSizeTYPE size_of =
        (fmi2StateSizeTYPE)symbol(lib, "fmi2SerializedFMUstateSize", &missing);
    fmi2SerializeTYPE serialize =
        (fmi2SerializeTYPE)symbol(lib, "fmi2SerializeFMUstate", &missing);
    fmi2DeSerializeTYPE deserialize =
        (fmi2DeSerializeTYPE)symbol(lib, "fmi2DeSerializeFMUstate", &missing);
    if (missing) return 0;
    fmi2FMUstate state = NULL, copy = NULL;
    size_t size = 0;
    char *bytes = NULL;
    int ok = get(fmu->instance, &state) == fmi2OK &&
             size_of(fmu->instance, state, &size) == fmi2OK && (bytes = malloc(size)) &&
             serialize(fmu->instance, state, bytes, size) == fmi2OK &&
             deserialize(fmu->instance, bytes, size, &copy) == fmi2OK &&
             set(fmu->instance, copy) == fmi2OK;
    ok &= release(fmu->instance, &state) == fmi2OK && release(fmu->instance, &copy) == fmi2OK;
    free(bytes);
    return ok;
}

static int initialize(Fmu *fmu, int n, char **settings) {
    return fmu->setupExperiment(fmu->instance, 0, 0.0, 0.0, 0, 0.0) == fmi2OK &&
           set_integers(fmu, n, settings) &&
           fmu->enterInitializationMode(fmu->instance) == fmi2OK &&
           fmu->exitInitializationMode(fmu->instance) == fmi2OK;
}

int main(int argc, char **argv) {
    log_instance_names = 1; /* two FMUs: say which one speaks */
    if (argc < 5) {
        fprintf(stderr, "usage: %s CONTROLLER_DIR PLANT_DIR STOP_TIME STEP_SIZE "
                "[--roundtrip] [NAME=INTEGER ...]\n", argv[0]);
        return 2;
    }
    const double stop_time = atof(argv[3]), h = atof(argv[4]);
    const int roundtrip = argc > 5 && !strcmp(argv[5], "--roundtrip");
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    Fmu ctrl = {0}, plant = {0};
    if (!load(&ctrl, argv[1], "controller", &callbacks) ||
        !load(&plant, argv[2], "plant", &callbacks)) {
        fprintf(stderr, "cannot load the FMUs\n");
        return 3;
    }
    fmi2ValueReference plant_out[6], plant_tau[3], ctrl_in[6], ctrl_out[6];
    if (!references(&plant, "q", 3, plant_out) || !references(&plant, "dq", 3, plant_out + 3) ||
        !references(&plant, "tau", 3, plant_tau) || !references(&ctrl, "q", 3, ctrl_in) ||
        !references(&ctrl, "dq", 3, ctrl_in + 3) || !references(&ctrl, "tau", 3, ctrl_out) ||
        !references(&ctrl, "lambda", 3, ctrl_out + 3))
        return 2;
    int failed = !initialize(&ctrl, argc - 5 - roundtrip, argv + 5 + roundtrip) ||
                 !initialize(&plant, 0, NULL);
    long steps = lround(stop_time / h);
    for (long n = 0; n <= steps && !failed; n++) {
        const double t = (double)n * h; /* t = t0 + n h, never accumulated */
        double state[6], signals[6];
        if (roundtrip && n == steps / 2)
            failed |= !state_roundtrip(&ctrl) || !state_roundtrip(&plant);
        failed |= plant.getReal(plant.instance, plant_out, 6, state) != fmi2OK;
        failed |= ctrl.setReal(ctrl.instance, ctrl_in, 6, state) != fmi2OK;
        failed |= ctrl.doStep(ctrl.instance, t, h, 1) != fmi2OK;
        failed |= ctrl.getReal(ctrl.instance, ctrl_out, 6, signals) != fmi2OK;
        printf("ROW %.17g", t);
        for (int i = 0; i < 3; i++) printf(" %.17g", state[i]);
        for (int i = 0; i < 6; i++) printf(" %.17g", signals[i]);
        printf("\n");
        if (n == steps) break; /* the last point needs the controller's output only */
        failed |= plant.setReal(plant.instance, plant_tau, 3, signals) != fmi2OK;
        failed |= plant.doStep(plant.instance, t, h, 1) != fmi2OK;
    }
    failed |= ctrl.terminate(ctrl.instance) != fmi2OK;
    failed |= plant.terminate(plant.instance) != fmi2OK;
    /* teardown milestones, so that a crash there (pythonfmu 0.7's, see fmu/README.md)
     * is told apart from a wrong run */
    printf("TERMINATED\n");
    fflush(stdout);
    ctrl.freeInstance(ctrl.instance);
    plant.freeInstance(plant.instance);
    printf("FREED\n");
    fflush(stdout);
    library_close(ctrl.library);
    library_close(plant.library);
    free(ctrl.xml);
    free(plant.xml);
    return failed ? 1 : 0;
}
