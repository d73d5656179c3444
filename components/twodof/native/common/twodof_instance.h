/*
 * twodof_instance.h -- the FMI layers' own data, the same for FMI 2.0 and FMI 3.0: one
 * instance, its snapshot layout, logging and the call-sequence state machine. Internal to the
 * layers (fmi2/twodof_fmi2.c, fmi3/twodof_fmi3.c); components never include it.
 *
 * Nothing here names a type of either standard: statuses are TwodofStatus (whose values are
 * those of fmi2Status and fmi3Status, OK = 0 ... Fatal = 4), and the host's callbacks come in
 * a TwodofHost that each layer fills from its own instantiate arguments (FMI 2.0: the
 * fmi2CallbackFunctions; FMI 3.0: logMessage and instanceEnvironment, no allocator).
 */
#ifndef TWODOF_INSTANCE_H
#define TWODOF_INSTANCE_H

#include <stddef.h>
#include <stdint.h>

#include "twodof_component.h"

/* -- statuses: the values of fmi2Status and fmi3Status ------------------------------------- */
typedef enum {
    TWODOF_STATUS_OK = 0,
    TWODOF_STATUS_WARNING = 1,
    TWODOF_STATUS_DISCARD = 2,
    TWODOF_STATUS_ERROR = 3,
    TWODOF_STATUS_FATAL = 4
} TwodofStatus;

/* -- the Co-Simulation states this FMU can be in (bit masks) -------------------------------- */
/* instantiated -> initialization mode -> step complete (FMI 3.0: step mode) -> terminated; any
 * call that returns an error leaves the instance in the error state (FMI 2.0, 2.1.3; FMI 3.0,
 * 2.2.4), from which only getters, SetFMUstate, Reset and FreeInstance lead on -- except a
 * refused FMU state (SetFMUstate, DeSerializeFMUstate, and the other state functions given a
 * state that is not one of this FMU): that is an error too, but changes nothing, not even the
 * state of the call sequence, so the instance goes on as before. The FMU never steps
 * asynchronously (no pending/failed/canceled states), has no event, configuration or clock
 * modes (FMI 3.0), and never returns Fatal. */
#define TWODOF_INSTANTIATED 0x01u
#define TWODOF_INITIALIZATION_MODE 0x02u
#define TWODOF_STEP_COMPLETE 0x04u
#define TWODOF_TERMINATED 0x08u
#define TWODOF_ERROR 0x10u
#define TWODOF_ANY_STATE 0x1Fu

/* -- log categories, as declared in modelDescription.xml (one bit each) --------------------- */
#define TWODOF_LOG_WARNING 0x01u
#define TWODOF_LOG_DISCARD 0x02u
#define TWODOF_LOG_ERROR 0x04u
#define TWODOF_LOG_FATAL 0x08u
#define TWODOF_LOG_ALL 0x10u
#define TWODOF_LOG_EVERYTHING 0x1Fu

/* -- a snapshot: everything an instance computes with, as one flat block of bytes ---------- */
/* The live state of an instance has exactly this layout, so GetFMUstate, SetFMUstate and
 * (de)serialization are plain copies: header, values[n_values] (every variable as a
 * double, value reference = index), resolutions[n_quantizers], then the component's model
 * state (model_size bytes, at a 16-byte boundary). Byte order and sizes are those of the
 * platform: a serialized state is read back on the same platform only (magic and size say).
 * A state coming back (SetFMUstate, DeSerializeFMUstate) is checked whole before it
 * is taken (twodof_check_state): the header (magic, version, GUID -- which hashes the
 * interface, the C code and the twodof version --, sizes), the type of every value, and for
 * an initialized instance its parameters as ExitInitializationMode checks them and the
 * model state against the one setup builds from them (the component's check). An FMU's FMI 3.0
 * twin has the FMI 2.0 GUID as its instantiationToken and the same layout and code, so a state
 * serialized by one is a state of the other. */
#define TWODOF_STATE_MAGIC 0x46444F54u /* "TODF" in little-endian byte order */
#define TWODOF_STATE_VERSION 1u

typedef struct {
    uint32_t magic;
    uint32_t version;
    uint64_t size;          /* bytes of the whole snapshot, this header included */
    char guid[48];          /* the FMU's GUID: a snapshot of another FMU is refused */
    uint64_t n_values;
    uint64_t n_quantizers;
    uint64_t model_size;
    uint32_t phase;         /* one of the TWODOF_* states above */
    uint32_t reserved;
    double time;            /* start time, then the end of the last step [s] */
} TwodofSnapshot;

struct TwodofInstance;

/** Hand one formatted message to the host's logger (written by each FMI layer). */
typedef void (*TwodofLogFunction)(const struct TwodofInstance *inst, TwodofStatus status,
                                  const char *category, const char *message);

/** Any function pointer: the host's logger, kept as it came, cast back by the layer's log. */
typedef void (*TwodofHostFunction)(void);

/** What an FMI layer passes on of its host (twodof_instance_new copies it). */
typedef struct {
    int fmi_version;              /* 2 or 3: names the standard and states in messages */
    TwodofLogFunction log;        /* the layer's forwarder; NULL: nothing is logged */
    TwodofHostFunction logger;    /* the host's logger; NULL: nothing is logged */
    void *environment;            /* the host's pointer, given back to its logger */
    void *(*allocate)(size_t count, size_t size);  /* NULL (with release): calloc */
    void (*release)(void *block);                  /* NULL (with allocate): free */
} TwodofHost;

/** One FMU instance (allocated in one block by the layer's instantiate function). */
typedef struct TwodofInstance {
    const TwodofComponent *component;
    TwodofHost host;                      /* allocate/release: the host's, or calloc/free */
    unsigned log_enabled;                 /* TWODOF_LOG_* bits */
    const char *name;
    TwodofSnapshot *live;                 /* the instance's state */
    TwodofSnapshot *candidate;            /* a state being checked (twodof_check_state) */
    TwodofSnapshot *fresh;                /* what setup builds from the candidate's values */
    double *values;                       /* into live */
    double *resolutions;                  /* into live: step of each quantizer, 0 = off */
    void *model;                          /* into live: the component's model state */
    double *applied;                      /* inputs as applied in the current step */
} TwodofInstance;

/** Bytes of a snapshot of this component (a multiple of 16). */
size_t twodof_snapshot_size(const TwodofComponent *component);

/** Create an instance (NULL on failure, logged); values at their start values. */
TwodofInstance *twodof_instance_new(const TwodofComponent *component, const char *name,
                                    const TwodofHost *host, int logging_on);

/** Free an instance with the allocator it was created with. */
void twodof_instance_free(TwodofInstance *inst);

/** Back to the state right after instantiation (start values, model state zero). */
void twodof_instance_reset(TwodofInstance *inst);

/** Whether snap is a complete snapshot of this FMU (same GUID, sizes and version). */
int twodof_snapshot_matches(const TwodofInstance *inst, const TwodofSnapshot *snap,
                            size_t size);

/** Whether size bytes at bytes (any alignment) are a state this instance can take: header,
 *  value types, and for an initialized state its parameters and model state. TWODOF_OK leaves
 *  a copy in inst->candidate; otherwise why says what is wrong. The instance is unchanged. */
int twodof_check_state(TwodofInstance *inst, const void *bytes, size_t size,
                       TwodofMessage *why);

/** Point values/resolutions/model of a snapshot block (used for the live state). */
void twodof_snapshot_parts(TwodofSnapshot *snap, double **values, double **resolutions,
                           void **model);

/* -- logging ------------------------------------------------------------------------------ */

/** Log a message (printf format) with the category of its status, if that is enabled. */
void twodof_log(const TwodofInstance *inst, TwodofStatus status, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/** Log an error, put the instance into the error state and return TWODOF_STATUS_ERROR. */
TwodofStatus twodof_error(TwodofInstance *inst, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/** Log an error and return TWODOF_STATUS_ERROR, changing nothing (a refused FMU state). */
TwodofStatus twodof_refuse(TwodofInstance *inst, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/** Enable or disable the log category named name; 0 if there is no such category. */
int twodof_set_category(TwodofInstance *inst, const char *name, int on);

/** 1 if the instance is in one of the states of mask, else log the wrong call and return 0. */
int twodof_allowed(TwodofInstance *inst, const char *function, unsigned mask);

/* -- the behaviour of twodof/fmu/slave.py (twodof_model.c) --------------------------------- */

/** ExitInitializationMode: check parameters, limits, resolutions; set up the model. */
TwodofStatus twodof_exit_initialization(TwodofInstance *inst);

/** DoStep: check and clip the inputs, step the model, quantize the outputs. */
TwodofStatus twodof_do_step(TwodofInstance *inst, double t, double h);

/** Before the values of a checked set are written: if the instance is initialized and the set
 *  writes a parameter (a tunable one, settable then), keep the live state (in inst->candidate,
 *  free between state calls) so that twodof_retune can undo it, and return 1; else 0. The
 *  value references are those of either FMI version (32-bit unsigned on every platform). */
int twodof_retune_begin(TwodofInstance *inst, const unsigned int *vr, size_t nvr);

/** After the values of a set whose state twodof_retune_begin kept are written: check every
 *  parameter as ExitInitializationMode does, then call the component's retune (if any). On
 *  failure the live state saved is restored (nothing changed) and the error logged, naming
 *  function: TWODOF_STATUS_ERROR (the error state, as every refused set). */
TwodofStatus twodof_retune(TwodofInstance *inst, const char *function);

/** Print the value of variable vr as the Python slave does (repr, int, True/False). */
char *twodof_format_value(const TwodofInstance *inst, size_t vr, char *buf, size_t size);

#endif /* TWODOF_INSTANCE_H */
