/*
 * host3.c -- a minimal FMI 3.0 Co-Simulation host for the AddressSanitizer test of the FMI 3.0
 * native FMUs (tests/test_native_fmi3.py), the twin of host.c. It loads an FMU's shared
 * library with dlopen and runs many complete life cycles through every kind of call a master
 * makes:
 *
 *   instantiate -> initialize -> STEPS steps (inputs set every step; every Float64 variable,
 *   arrays included, read in one fmi3GetFloat64 call) -> get/serialize/deserialize/set FMU
 *   state, replayed steps compared bit for bit -> a NaN input (fmi3Error expected), a wrong
 *   nValues (fmi3Error expected) and recovery by fmi3SetFMUState -> reset (every 10th cycle)
 *   -> terminate -> free
 *
 * with the host's logger on even cycles and none (NULL) on odd cycles; and, once, a wrong
 * instantiationToken and eventModeUsed = true, both refused (NULL).
 *
 * usage: host3 LIBRARY TOKEN CYCLES STEPS STEP_SIZE INPUT_VRS READ_VRS
 *        INPUT_VRS: Float64 inputs, comma-separated value references; READ_VRS: Float64
 *        variables to read, "vr" for a scalar or "vr*n" for an array of n values. Exit status
 *        0 when every call returned what it should; a message on stderr otherwise.
 *
 * Build: cc -std=c99 -fsanitize=address -I<fmu>/sources host3.c -ldl -lm
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"

#define MAX_VRS 256
#define MAX_VALUES 4096

typedef struct {
    fmi3InstantiateCoSimulationTYPE *instantiate;
    fmi3FreeInstanceTYPE *free_instance;
    fmi3EnterInitializationModeTYPE *enter_initialization;
    fmi3ExitInitializationModeTYPE *exit_initialization;
    fmi3TerminateTYPE *terminate;
    fmi3ResetTYPE *reset;
    fmi3SetFloat64TYPE *set_float64;
    fmi3GetFloat64TYPE *get_float64;
    fmi3DoStepTYPE *do_step;
    fmi3GetFMUStateTYPE *get_state;
    fmi3SetFMUStateTYPE *set_state;
    fmi3FreeFMUStateTYPE *free_state;
    fmi3SerializedFMUStateSizeTYPE *serialized_size;
    fmi3SerializeFMUStateTYPE *serialize;
    fmi3DeserializeFMUStateTYPE *deserialize;
} Api;

/* What the host reads: value references and the number of values they have together. */
typedef struct {
    fmi3ValueReference vr[MAX_VRS];
    size_t n;
    size_t n_values;
} Refs;

static long errors_logged = 0;

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    (void)env;
    (void)category;
    (void)message;
    if (status >= fmi3Error) errors_logged++;
}

static int fail(const char *what, int cycle, int step)
{
    fprintf(stderr, "host3: %s (cycle %d, step %d)\n", what, cycle, step);
    return 1;
}

static void *symbol(void *library, const char *name)
{
    void *p = dlsym(library, name);
    if (p == NULL) fprintf(stderr, "host3: missing symbol %s\n", name);
    return p;
}

static int bind(void *library, Api *api)
{
    api->instantiate =
        (fmi3InstantiateCoSimulationTYPE *)symbol(library, "fmi3InstantiateCoSimulation");
    api->free_instance = (fmi3FreeInstanceTYPE *)symbol(library, "fmi3FreeInstance");
    api->enter_initialization =
        (fmi3EnterInitializationModeTYPE *)symbol(library, "fmi3EnterInitializationMode");
    api->exit_initialization =
        (fmi3ExitInitializationModeTYPE *)symbol(library, "fmi3ExitInitializationMode");
    api->terminate = (fmi3TerminateTYPE *)symbol(library, "fmi3Terminate");
    api->reset = (fmi3ResetTYPE *)symbol(library, "fmi3Reset");
    api->set_float64 = (fmi3SetFloat64TYPE *)symbol(library, "fmi3SetFloat64");
    api->get_float64 = (fmi3GetFloat64TYPE *)symbol(library, "fmi3GetFloat64");
    api->do_step = (fmi3DoStepTYPE *)symbol(library, "fmi3DoStep");
    api->get_state = (fmi3GetFMUStateTYPE *)symbol(library, "fmi3GetFMUState");
    api->set_state = (fmi3SetFMUStateTYPE *)symbol(library, "fmi3SetFMUState");
    api->free_state = (fmi3FreeFMUStateTYPE *)symbol(library, "fmi3FreeFMUState");
    api->serialized_size =
        (fmi3SerializedFMUStateSizeTYPE *)symbol(library, "fmi3SerializedFMUStateSize");
    api->serialize = (fmi3SerializeFMUStateTYPE *)symbol(library, "fmi3SerializeFMUState");
    api->deserialize = (fmi3DeserializeFMUStateTYPE *)symbol(library, "fmi3DeserializeFMUState");
    return api->instantiate && api->free_instance && api->enter_initialization
           && api->exit_initialization && api->terminate && api->reset && api->set_float64
           && api->get_float64 && api->do_step && api->get_state && api->set_state
           && api->free_state && api->serialized_size && api->serialize && api->deserialize;
}

/* "1,2*4,7" -> vr {1, 2, 7}, 1 + 4 + 1 values. */
static void parse_refs(const char *text, Refs *refs)
{
    char *end;
    refs->n = 0;
    refs->n_values = 0;
    while (*text != '\0' && refs->n < MAX_VRS) {
        unsigned long count = 1;
        refs->vr[refs->n] = (fmi3ValueReference)strtoul(text, &end, 10);
        if (end == text) break;
        text = end;
        if (*text == '*') {
            count = strtoul(text + 1, &end, 10);
            text = end;
        }
        if (refs->n_values + count > MAX_VALUES) break;
        refs->n++;
        refs->n_values += count;
        if (*text == ',') text++;
    }
}

/* A varied input signal that also drives the actuators into their limits. */
static void inputs_at(int k, size_t n, double *u)
{
    size_t i;
    for (i = 0; i < n; i++) u[i] = 20.0 * sin(0.01 * k + (double)i);
}

/* STEPS steps from step k0 on; the values read after the last step in last[]. */
static int run_steps(const Api *api, fmi3Instance c, int k0, int steps, double h,
                     const Refs *in, const Refs *out, double *last, int cycle)
{
    double u[MAX_VRS];
    fmi3Boolean event, terminate, early;
    fmi3Float64 reached;
    int k;
    for (k = k0; k < k0 + steps; k++) {
        inputs_at(k, in->n, u);
        if (api->set_float64(c, in->vr, in->n, u, in->n) != fmi3OK)
            return fail("fmi3SetFloat64", cycle, k);
        if (api->do_step(c, k * h, h, fmi3True, &event, &terminate, &early, &reached) != fmi3OK)
            return fail("fmi3DoStep", cycle, k);
        if (event || terminate || early || reached != k * h + h)
            return fail("fmi3DoStep out arguments", cycle, k);
        if (api->get_float64(c, out->vr, out->n, last, out->n_values) != fmi3OK)
            return fail("fmi3GetFloat64", cycle, k);
    }
    return 0;
}

/* Save the state half way, serialize it, run on, go back and check the replay. */
static int check_states(const Api *api, fmi3Instance c, int half, int steps, double h,
                        const Refs *in, const Refs *out, int cycle)
{
    static double first[MAX_VALUES], again[MAX_VALUES];
    fmi3FMUState saved = NULL, copy = NULL;
    fmi3Byte *bytes;
    fmi3Boolean event, terminate, early;
    fmi3Float64 reached;
    size_t size = 0;
    double nan_input[MAX_VRS];
    size_t i;
    if (api->get_state(c, &saved) != fmi3OK) return fail("fmi3GetFMUState", cycle, half);
    if (api->get_state(c, &saved) != fmi3OK) return fail("fmi3GetFMUState again", cycle, half);
    if (api->serialized_size(c, saved, &size) != fmi3OK || size == 0)
        return fail("fmi3SerializedFMUStateSize", cycle, half);
    bytes = (fmi3Byte *)malloc(size);
    if (bytes == NULL) return fail("malloc", cycle, half);
    if (api->serialize(c, saved, bytes, size) != fmi3OK
        || api->deserialize(c, bytes, size, &copy) != fmi3OK) {
        free(bytes);
        return fail("(de)serialize", cycle, half);
    }
    free(bytes);
    if (run_steps(api, c, half, steps - half, h, in, out, first, cycle)) return 1;
    /* an invalid input is an error, and so is a wrong nValues; a saved state recovers */
    for (i = 0; i < in->n; i++) nan_input[i] = NAN;
    if (in->n > 0) {
        if (api->set_float64(c, in->vr, in->n, nan_input, in->n) != fmi3OK)
            return fail("set NaN", cycle, steps);
        if (api->do_step(c, steps * h, h, fmi3True, &event, &terminate, &early, &reached)
            != fmi3Error)
            return fail("NaN input accepted", cycle, steps);
        if (reached != (steps - 1) * h + h)  /* the end of the last step that succeeded */
            return fail("lastSuccessfulTime of a failed step", cycle, steps);
    }
    if (api->get_float64(c, out->vr, out->n, again, out->n_values + 1) != fmi3Error)
        return fail("a wrong nValues accepted", cycle, steps);
    if (api->set_state(c, copy) != fmi3OK) return fail("fmi3SetFMUState", cycle, half);
    if (run_steps(api, c, half, steps - half, h, in, out, again, cycle)) return 1;
    if (memcmp(first, again, sizeof(double) * out->n_values) != 0)
        return fail("replay from a deserialized state differs", cycle, steps);
    if (api->free_state(c, &saved) != fmi3OK || api->free_state(c, &copy) != fmi3OK
        || saved != NULL || copy != NULL)
        return fail("fmi3FreeFMUState", cycle, steps);
    return 0;
}

static int initialize(const Api *api, fmi3Instance c, int cycle)
{
    if (api->enter_initialization(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) != fmi3OK
        || api->exit_initialization(c) != fmi3OK)
        return fail("initialization", cycle, 0);
    return 0;
}

static fmi3Instance instantiate(const Api *api, const char *token, fmi3Boolean logging_on,
                                fmi3Boolean event_mode, fmi3LogMessageCallback log)
{
    return api->instantiate("host3", token, "file:///tmp", fmi3False, logging_on, event_mode,
                            fmi3False, NULL, 0, NULL, log, NULL);
}

static int one_cycle(const Api *api, const char *token, int cycle, int steps, double h,
                     const Refs *in, const Refs *out)
{
    static double last[MAX_VALUES];
    int half = steps / 2;
    fmi3Instance c = instantiate(api, token, cycle % 3 == 0, fmi3False,
                                 cycle % 2 ? NULL : logger);
    if (c == NULL) return fail("fmi3InstantiateCoSimulation", cycle, 0);
    if (initialize(api, c, cycle)) return 1;
    if (run_steps(api, c, 0, half, h, in, out, last, cycle)) return 1;
    if (check_states(api, c, half, steps, h, in, out, cycle)) return 1;
    if (cycle % 10 == 0) {
        if (api->reset(c) != fmi3OK) return fail("fmi3Reset", cycle, steps);
        if (initialize(api, c, cycle)) return 1;
        if (run_steps(api, c, 0, 10, h, in, out, last, cycle)) return 1;
    }
    if (api->terminate(c) != fmi3OK) return fail("fmi3Terminate", cycle, steps);
    api->free_instance(c);
    return 0;
}

int main(int argc, char **argv)
{
    Refs in, out;
    int cycles, steps, cycle;
    long expected;
    double h;
    void *library;
    Api api;
    if (argc != 8) {
        fprintf(stderr, "usage: host3 LIBRARY TOKEN CYCLES STEPS STEP_SIZE INPUT_VRS READ_VRS\n");
        return 2;
    }
    cycles = atoi(argv[3]);
    steps = atoi(argv[4]);
    h = strtod(argv[5], NULL);
    parse_refs(argv[6], &in);
    parse_refs(argv[7], &out);
    library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (library == NULL) {
        fprintf(stderr, "host3: dlopen: %s\n", dlerror());
        return 1;
    }
    if (!bind(library, &api)) return 1;
    if (instantiate(&api, "{not-the-token}", fmi3False, fmi3False, logger) != NULL)
        return fail("a wrong instantiationToken was accepted", -1, 0);
    if (instantiate(&api, argv[2], fmi3False, fmi3True, logger) != NULL)
        return fail("eventModeUsed was accepted", -1, 0);
    for (cycle = 0; cycle < cycles; cycle++)
        if (one_cycle(&api, argv[2], cycle, steps, h, &in, &out)) return 1;
    dlclose(library);
    /* per logged cycle (even ones): the NaN input and the wrong nValues; and the two refused
     * instantiations */
    expected = (long)((cycles + 1) / 2) * ((in.n > 0 ? 1 : 0) + 1) + 2;
    printf("host3: %d cycles of %d steps, %ld errors logged (expected: %ld)\n", cycles, steps,
           errors_logged, expected);
    return errors_logged == expected ? 0 : 1;
}
