/*
 * host.c -- a minimal FMI 2.0 Co-Simulation host for the AddressSanitizer test of the native
 * FMUs (tests/test_native.py). It loads an FMU's shared library with dlopen and runs many
 * complete life cycles through every kind of call a master makes:
 *
 *   instantiate -> setup -> initialize -> STEPS steps (inputs set every step, outputs read)
 *   -> get/serialize/deserialize/set FMU state, replayed steps compared bit for bit
 *   -> a NaN input (fmi2Error expected) and recovery by fmi2SetFMUstate
 *   -> reset (every 10th cycle) -> terminate -> free
 *
 * with the host's allocator on even cycles and without one (NULL callbacks) on odd cycles.
 *
 * usage: host LIBRARY GUID CYCLES STEPS STEP_SIZE INPUT_VRS OUTPUT_VRS
 *        (value references comma-separated, Real variables). Exit status 0 when every call
 *        returned what it should; a message on stderr otherwise.
 *
 * Build: cc -std=c99 -fsanitize=address -I<fmu>/sources host.c -ldl -lm
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

#define MAX_VRS 256

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization;
    fmi2ExitInitializationModeTYPE *exit_initialization;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
} Api;

static long errors_logged = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    (void)name;
    (void)category;
    (void)message;
    if (status >= fmi2Error) errors_logged++;
}

static int fail(const char *what, int cycle, int step)
{
    fprintf(stderr, "host: %s (cycle %d, step %d)\n", what, cycle, step);
    return 1;
}

static void *symbol(void *library, const char *name)
{
    void *p = dlsym(library, name);
    if (p == NULL) fprintf(stderr, "host: missing symbol %s\n", name);
    return p;
}

static int bind(void *library, Api *api)
{
    api->instantiate = (fmi2InstantiateTYPE *)symbol(library, "fmi2Instantiate");
    api->free_instance = (fmi2FreeInstanceTYPE *)symbol(library, "fmi2FreeInstance");
    api->setup_experiment = (fmi2SetupExperimentTYPE *)symbol(library, "fmi2SetupExperiment");
    api->enter_initialization =
        (fmi2EnterInitializationModeTYPE *)symbol(library, "fmi2EnterInitializationMode");
    api->exit_initialization =
        (fmi2ExitInitializationModeTYPE *)symbol(library, "fmi2ExitInitializationMode");
    api->terminate = (fmi2TerminateTYPE *)symbol(library, "fmi2Terminate");
    api->reset = (fmi2ResetTYPE *)symbol(library, "fmi2Reset");
    api->set_real = (fmi2SetRealTYPE *)symbol(library, "fmi2SetReal");
    api->get_real = (fmi2GetRealTYPE *)symbol(library, "fmi2GetReal");
    api->do_step = (fmi2DoStepTYPE *)symbol(library, "fmi2DoStep");
    api->get_state = (fmi2GetFMUstateTYPE *)symbol(library, "fmi2GetFMUstate");
    api->set_state = (fmi2SetFMUstateTYPE *)symbol(library, "fmi2SetFMUstate");
    api->free_state = (fmi2FreeFMUstateTYPE *)symbol(library, "fmi2FreeFMUstate");
    api->serialized_size =
        (fmi2SerializedFMUstateSizeTYPE *)symbol(library, "fmi2SerializedFMUstateSize");
    api->serialize = (fmi2SerializeFMUstateTYPE *)symbol(library, "fmi2SerializeFMUstate");
    api->deserialize = (fmi2DeSerializeFMUstateTYPE *)symbol(library, "fmi2DeSerializeFMUstate");
    return api->instantiate && api->free_instance && api->setup_experiment
           && api->enter_initialization && api->exit_initialization && api->terminate
           && api->reset && api->set_real && api->get_real && api->do_step && api->get_state
           && api->set_state && api->free_state && api->serialized_size && api->serialize
           && api->deserialize;
}

/* "1,2,3" -> {1, 2, 3}; returns the count. */
static size_t parse_vrs(const char *text, fmi2ValueReference *vrs)
{
    size_t n = 0;
    char *end;
    while (*text != '\0' && n < MAX_VRS) {
        vrs[n++] = (fmi2ValueReference)strtoul(text, &end, 10);
        if (end == text) break;
        text = (*end == ',') ? end + 1 : end;
    }
    return n;
}

/* A varied input signal that also drives the actuators into their limits. */
static void inputs_at(int k, size_t n, double *u)
{
    size_t i;
    for (i = 0; i < n; i++) u[i] = 20.0 * sin(0.01 * k + (double)i);
}

/* STEPS steps from step k0 on; the outputs of the last step in last[]. */
static int run_steps(const Api *api, fmi2Component c, int k0, int steps, double h,
                     const fmi2ValueReference *in, size_t n_in, const fmi2ValueReference *out,
                     size_t n_out, double *last, int cycle)
{
    double u[MAX_VRS];
    int k;
    for (k = k0; k < k0 + steps; k++) {
        inputs_at(k, n_in, u);
        if (api->set_real(c, in, n_in, u) != fmi2OK) return fail("fmi2SetReal", cycle, k);
        if (api->do_step(c, k * h, h, fmi2True) != fmi2OK) return fail("fmi2DoStep", cycle, k);
        if (api->get_real(c, out, n_out, last) != fmi2OK) return fail("fmi2GetReal", cycle, k);
    }
    return 0;
}

/* Save the state half way, serialize it, run on, go back and check the replay. */
static int check_states(const Api *api, fmi2Component c, int half, int steps, double h,
                        const fmi2ValueReference *in, size_t n_in,
                        const fmi2ValueReference *out, size_t n_out, int cycle)
{
    double first[MAX_VRS], again[MAX_VRS];
    fmi2FMUstate saved = NULL, copy = NULL;
    fmi2Byte *bytes;
    size_t size = 0;
    double nan_input[MAX_VRS];
    size_t i;
    if (api->get_state(c, &saved) != fmi2OK) return fail("fmi2GetFMUstate", cycle, half);
    if (api->get_state(c, &saved) != fmi2OK) return fail("fmi2GetFMUstate again", cycle, half);
    if (api->serialized_size(c, saved, &size) != fmi2OK || size == 0)
        return fail("fmi2SerializedFMUstateSize", cycle, half);
    bytes = (fmi2Byte *)malloc(size);
    if (bytes == NULL) return fail("malloc", cycle, half);
    if (api->serialize(c, saved, bytes, size) != fmi2OK
        || api->deserialize(c, bytes, size, &copy) != fmi2OK) {
        free(bytes);
        return fail("(de)serialize", cycle, half);
    }
    free(bytes);
    if (run_steps(api, c, half, steps - half, h, in, n_in, out, n_out, first, cycle)) return 1;
    /* an invalid input is an error, and a saved state recovers from it */
    for (i = 0; i < n_in; i++) nan_input[i] = NAN;
    if (n_in > 0) {
        if (api->set_real(c, in, n_in, nan_input) != fmi2OK) return fail("set NaN", cycle, steps);
        if (api->do_step(c, steps * h, h, fmi2True) != fmi2Error)
            return fail("NaN input accepted", cycle, steps);
    }
    if (api->set_state(c, copy) != fmi2OK) return fail("fmi2SetFMUstate", cycle, half);
    if (run_steps(api, c, half, steps - half, h, in, n_in, out, n_out, again, cycle)) return 1;
    if (memcmp(first, again, sizeof(double) * n_out) != 0)
        return fail("replay from a deserialized state differs", cycle, steps);
    if (api->free_state(c, &saved) != fmi2OK || api->free_state(c, &copy) != fmi2OK
        || saved != NULL || copy != NULL)
        return fail("fmi2FreeFMUstate", cycle, steps);
    return 0;
}

static int initialize(const Api *api, fmi2Component c, int cycle)
{
    if (api->setup_experiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) != fmi2OK
        || api->enter_initialization(c) != fmi2OK || api->exit_initialization(c) != fmi2OK)
        return fail("initialization", cycle, 0);
    return 0;
}

static int one_cycle(const Api *api, const char *guid, int cycle, int steps, double h,
                     const fmi2ValueReference *in, size_t n_in, const fmi2ValueReference *out,
                     size_t n_out)
{
    fmi2CallbackFunctions with = {logger, calloc, free, NULL, NULL};
    fmi2CallbackFunctions without = {logger, NULL, NULL, NULL, NULL};
    double last[MAX_VRS];
    int half = steps / 2;
    fmi2Component c = api->instantiate("host", fmi2CoSimulation, guid, "file:///tmp",
                                       cycle % 2 ? &without : &with, fmi2False, cycle % 3 == 0);
    if (c == NULL) return fail("fmi2Instantiate", cycle, 0);
    if (initialize(api, c, cycle)) return 1;
    if (run_steps(api, c, 0, half, h, in, n_in, out, n_out, last, cycle)) return 1;
    if (check_states(api, c, half, steps, h, in, n_in, out, n_out, cycle)) return 1;
    if (cycle % 10 == 0) {
        if (api->reset(c) != fmi2OK) return fail("fmi2Reset", cycle, steps);
        if (initialize(api, c, cycle)) return 1;
        if (run_steps(api, c, 0, 10, h, in, n_in, out, n_out, last, cycle)) return 1;
    }
    if (api->terminate(c) != fmi2OK) return fail("fmi2Terminate", cycle, steps);
    api->free_instance(c);
    return 0;
}

int main(int argc, char **argv)
{
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference in[MAX_VRS], out[MAX_VRS];
    size_t n_in, n_out;
    int cycles, steps, cycle;
    long expected;
    double h;
    void *library;
    Api api;
    if (argc != 8) {
        fprintf(stderr, "usage: host LIBRARY GUID CYCLES STEPS STEP_SIZE INPUT_VRS OUTPUT_VRS\n");
        return 2;
    }
    cycles = atoi(argv[3]);
    steps = atoi(argv[4]);
    h = strtod(argv[5], NULL);
    n_in = parse_vrs(argv[6], in);
    n_out = parse_vrs(argv[7], out);
    library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "host: dlopen: %s\n", dlerror());
        return 1;
    }
    if (!bind(library, &api)) return 1;
    if (api.instantiate("host", fmi2CoSimulation, "{not-the-guid}", "", &callbacks, fmi2False,
                        fmi2False) != NULL)
        return fail("a wrong GUID was accepted", -1, 0);
    for (cycle = 0; cycle < cycles; cycle++)
        if (one_cycle(&api, argv[2], cycle, steps, h, in, n_in, out, n_out)) return 1;
    dlclose(library);
    /* one error per cycle (the NaN input), and the wrong GUID */
    expected = (n_in > 0 ? cycles : 0) + 1;
    printf("host: %d cycles of %d steps, %ld errors logged (expected: %ld)\n", cycles, steps,
           errors_logged, expected);
    return errors_logged == expected ? 0 : 1;
}
