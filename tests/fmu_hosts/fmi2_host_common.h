/*
 * What the C masters in this folder share: the FMI 2.0 types they call the FMU through
 * (as fmi2TypesPlatform.h / fmi2FunctionTypes.h declare them) and the reading of a
 * modelDescription.xml (the whole file, an attribute of an element) and the logger.
 * Include it after fmi2_platform.h.
 */
#ifndef FMI2_HOST_COMMON_H
#define FMI2_HOST_COMMON_H

#include <stdarg.h>

/* ---- FMI 2.0 types (fmi2TypesPlatform.h / fmi2FunctionTypes.h) ---- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*fmi2InstantiateTYPE)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                             const fmi2CallbackFunctions *, fmi2Boolean,
                                             fmi2Boolean);
typedef void (*fmi2FreeInstanceTYPE)(fmi2Component);
typedef fmi2Status (*fmi2SetupExperimentTYPE)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                              fmi2Boolean, fmi2Real);
typedef fmi2Status (*fmi2ComponentTYPE)(fmi2Component);
typedef fmi2Status (*fmi2GetSetRealTYPE)(fmi2Component, const fmi2ValueReference[], size_t,
                                         fmi2Real[]);
typedef fmi2Status (*fmi2DoStepTYPE)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*fmi2GetRealStatusTYPE)(fmi2Component, fmi2StatusKind, fmi2Real *);
typedef fmi2Status (*fmi2SetIntegerTYPE)(fmi2Component, const fmi2ValueReference[], size_t,
                                         const int[]);

/* The functions both masters call, as members of their struct of an FMU's functions. */
#define FMI2_HOST_FUNCTIONS                                                       \
    fmi2InstantiateTYPE instantiate;                                              \
    fmi2FreeInstanceTYPE freeInstance;                                            \
    fmi2SetupExperimentTYPE setupExperiment;                                      \
    fmi2ComponentTYPE enterInitializationMode, exitInitializationMode, terminate; \
    fmi2GetSetRealTYPE getReal, setReal;                                          \
    fmi2DoStepTYPE doStep;

/* The whole file at `path`, NUL-terminated (malloc'd), or NULL. */
static inline char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = malloc((size_t)size + 1);
    if (text && fread(text, 1, (size_t)size, f) != (size_t)size) {
        free(text);
        text = NULL;
    }
    if (text) text[size] = '\0';
    fclose(f);
    return text;
}

/* Copy the value of attribute `name` found in the element starting at `element`. */
static inline int attribute(const char *element, const char *name, char *out, size_t size) {
    if (!element) return 0;
    const char *end = strchr(element, '>');
    char key[128];
    snprintf(key, sizeof key, " %s=\"", name);
    const char *at = strstr(element, key);
    if (!at || (end && at > end)) return 0;
    at += strlen(key);
    const char *close = strchr(at, '"');
    if (!close || (size_t)(close - at) >= size) return 0;
    memcpy(out, at, (size_t)(close - at));
    out[close - at] = '\0';
    return 1;
}


/* Whether a log line names the instance ("LOG <instance> status=<s>: <message>", for a
 * master of several FMUs) or the category ("LOG status=<s> category=<c>: <message>"). */
static int log_instance_names = 0;

/* The FMU's log callback: one line on stdout per message, flushed. */
static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    if (log_instance_names)
        printf("LOG %s status=%d: %s\n", instance ? instance : "", (int)status, text);
    else
        printf("LOG status=%d category=%s: %s\n", (int)status, category ? category : "", text);
    fflush(stdout);
}

#endif
