/* A plain C FMI 2.0 co-simulation host, as Simulink or Dymola load an FMU.
 *
 *   fmi2_cycles LIBRARY.so GUID RESOURCE_URI STEP CYCLES STEPS VR [VR ...]
 *
 * loads the FMU's shared library and runs CYCLES times in one process:
 * instantiate, setup, initialise, STEPS doSteps of STEP seconds, read the real
 * variables VR, get / set / free an FMU state around one more step, read them
 * again (they must be finite and equal to the values before that step: the
 * state was restored), terminate, free. An argument int:VR=VALUE or
 * real:VR=VALUE instead of a VR sets that Integer or Real parameter in
 * Initialization Mode. Exit status 0 when every call returned fmi2OK (or
 * fmi2Warning) and every value was finite and restored; 1 otherwise. Anything
 * the library corrupts shows up at exit (glibc's malloc checks abort: 134).
 * The prototypes are the FMI 2.0 standard's C API, declared here so that the
 * host needs no headers.
 */
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef const char *fmi2String;
typedef int fmi2Status; /* 0 OK, 1 Warning, 2 Discard, 3 Error, 4 Fatal, 5 Pending */
enum { fmi2ModelExchange, fmi2CoSimulation };

typedef struct {
    void (*logger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*Instantiate)(fmi2String, int, fmi2String, fmi2String,
                                     const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*Setup)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                            fmi2Real);
typedef fmi2Status (*Plain)(fmi2Component);
typedef fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*GetState)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*SetState)(fmi2Component, fmi2FMUstate);
typedef fmi2Status (*FreeState)(fmi2Component, fmi2FMUstate *);
typedef fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference *, size_t, fmi2Real *);
typedef fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference *, size_t,
                              const fmi2Real *);
typedef fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference *, size_t, const int *);
typedef void (*FreeInstance)(fmi2Component);

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    if (status >= 3) { /* errors only: the FMU's own words */
        va_list args;
        va_start(args, message);
        fprintf(stderr, "[%s %s] ", name, category);
        vfprintf(stderr, message, args);
        fputc('\n', stderr);
        va_end(args);
    }
}

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing %s: %s\n", name, dlerror());
        exit(1);
    }
    return f;
}

#define CHECK(call)                                                                  \
    do {                                                                             \
        fmi2Status s_ = (call);                                                      \
        if (s_ > 1) {                                                                \
            fprintf(stderr, "cycle %d: %s returned status %d\n", cycle, #call, s_); \
            return 1;                                                                \
        }                                                                            \
    } while (0)

int main(int argc, char **argv) {
    if (argc < 8) {
        fprintf(stderr, "usage: %s LIBRARY GUID RESOURCE_URI STEP CYCLES STEPS VR...\n", argv[0]);
        return 2;
    }
    const char *guid = argv[2], *resources = argv[3];
    double h = atof(argv[4]);
    int cycles = atoi(argv[5]), steps = atoi(argv[6]);
    size_t n = (size_t)(argc - 7), nvr = 0, nint = 0, nreal = 0;
    fmi2ValueReference *vr = calloc(n, sizeof *vr);
    fmi2Real *values = calloc(n, sizeof *values), *before = calloc(n, sizeof *before);
    fmi2ValueReference *int_vr = calloc(n, sizeof *int_vr), *real_vr = calloc(n, sizeof *real_vr);
    int *int_values = calloc(n, sizeof *int_values);
    fmi2Real *real_values = calloc(n, sizeof *real_values);
    for (size_t i = 0; i < n; i++) {
        const char *arg = argv[7 + i];
        const char *eq = strchr(arg, '=');
        if (strncmp(arg, "int:", 4) == 0 && eq) {
            int_vr[nint] = (fmi2ValueReference)atoi(arg + 4);
            int_values[nint++] = atoi(eq + 1);
        } else if (strncmp(arg, "real:", 5) == 0 && eq) {
            real_vr[nreal] = (fmi2ValueReference)atoi(arg + 5);
            real_values[nreal++] = atof(eq + 1);
        } else {
            vr[nvr++] = (fmi2ValueReference)atoi(arg);
        }
    }

    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 1;
    }
    Instantiate instantiate = (Instantiate)symbol(lib, "fmi2Instantiate");
    Setup setup = (Setup)symbol(lib, "fmi2SetupExperiment");
    Plain enter = (Plain)symbol(lib, "fmi2EnterInitializationMode");
    Plain leave = (Plain)symbol(lib, "fmi2ExitInitializationMode");
    DoStep do_step = (DoStep)symbol(lib, "fmi2DoStep");
    GetState get_state = (GetState)symbol(lib, "fmi2GetFMUstate");
    SetState set_state = (SetState)symbol(lib, "fmi2SetFMUstate");
    FreeState free_state = (FreeState)symbol(lib, "fmi2FreeFMUstate");
    GetReal get_real = (GetReal)symbol(lib, "fmi2GetReal");
    SetReal set_real = (SetReal)symbol(lib, "fmi2SetReal");
    SetInteger set_integer = (SetInteger)symbol(lib, "fmi2SetInteger");
    Plain terminate = (Plain)symbol(lib, "fmi2Terminate");
    FreeInstance free_instance = (FreeInstance)symbol(lib, "fmi2FreeInstance");
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

    for (int cycle = 0; cycle < cycles; cycle++) {
        fmi2Component c = instantiate("host", fmi2CoSimulation, guid, resources, &callbacks, 0, 0);
        if (!c) {
            fprintf(stderr, "cycle %d: fmi2Instantiate returned NULL\n", cycle);
            return 1;
        }
        double t = 0.0;
        CHECK(setup(c, 0, 0.0, 0.0, 0, 0.0));
        CHECK(enter(c));
        if (nint) CHECK(set_integer(c, int_vr, nint, int_values));
        if (nreal) CHECK(set_real(c, real_vr, nreal, real_values));
        CHECK(leave(c));
        for (int k = 0; k < steps; k++, t += h) CHECK(do_step(c, t, h, 1));
        CHECK(get_real(c, vr, nvr, before));
        fmi2FMUstate state = NULL;
        CHECK(get_state(c, &state));
        CHECK(do_step(c, t, h, 1));
        CHECK(set_state(c, state));
        CHECK(free_state(c, &state));
        CHECK(get_real(c, vr, nvr, values));
        for (size_t i = 0; i < nvr; i++) {
            if (!isfinite(values[i])) {
                fprintf(stderr, "cycle %d: value reference %u is %g\n", cycle, vr[i], values[i]);
                return 1;
            }
            if (values[i] != before[i]) {
                fprintf(stderr, "cycle %d: value reference %u is %.17g after fmi2SetFMUstate, %.17g "
                        "before the step it undid\n", cycle, vr[i], values[i], before[i]);
                return 1;
            }
        }
        CHECK(terminate(c));
        free_instance(c);
    }
    free(vr);
    free(values);
    free(before);
    free(int_vr);
    free(int_values);
    free(real_vr);
    free(real_values);
    printf("%d cycles of %d steps: ok\n", cycles, steps);
    return 0;
}
