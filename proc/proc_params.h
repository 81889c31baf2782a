/* proc_params.h - the one table of every option of the processes.
 *
 * Each run parameter (the learning rates, the world's rewards, the trial
 * counts...) and each process option (LCM URL, time-outs, fault injection,
 * checkpoints...) is one entry of proc_params_table (proc_params.c): its
 * command-line name, type, range, default, one-line help, whether it is
 * built into the ROM, which programs take it, its make variable and its
 * summary.json key. From the table come:
 *  - every C main's option parser and --help text (proc_params_parse);
 *  - build/apq_params.json (the Python tools) and build/apq_params.mk (the
 *    Makefile's defaults), written by build/bin/apq_params (params_main.c);
 *  - the conversions to the cores' parameter structs (proc_params_to_*).
 * Host side only: the table holds doubles; the firmware core never sees it
 * (the firmware image gets its defaults as integers in apq_map_config.h). */
#ifndef PROC_PARAMS_H
#define PROC_PARAMS_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "apq_rom_text.h"
#include "apq_types.h"
#include "proc_util.h"
#include "q16_double.h"
#include "sim_run.h"
#include "sim_verdict.h"
#include "sim_world.h"

/* The programs an option belongs to (bits of proc_param_t.scopes). */
enum {
    PROC_SIM = 1u << 0,    /* build/bin/apq_sim */
    PROC_ROBOT = 1u << 1,  /* build/maps/<map>/apq_robot */
    PROC_BATCH = 1u << 2,  /* build/maps/<map>/apq_batch */
    PROC_ROMGEN = 1u << 3, /* build/bin/apq_romgen */
    PROC_SIMRUN = 1u << 4, /* python -m apq_tools sim-run, and make sim-run */
    PROC_BRIDGE = 1u << 5, /* build/bin/apq_bridge: a robot's options, then its serial line's */
    PROC_NUM_SCOPES = 6
};

typedef enum {
    PROC_REAL,   /* double in [lo, hi] */
    PROC_INT,    /* int64 in [ilo, ihi] */
    PROC_U64,    /* any uint64 (decimal, 0x hex or 0 octal) */
    PROC_TEXT,   /* a string of at most max_len characters (0: any) */
    PROC_CHOICE, /* one of the '|'-separated words of `choices` */
    PROC_FLAG,   /* no argument */
    PROC_SEEDS   /* a uint64 A or an inclusive range A-B of at most 100000 */
} proc_kind_t;

enum {
    PROC_F_ROM = 1u << 0,      /* built into the robots' ROM (apq_romgen): the world must agree */
    PROC_F_REQUIRED = 1u << 1, /* no default: the program refuses to run without it */
    PROC_F_UNSET = 1u << 2,    /* no default: off (or decided by the program) unless given */
    PROC_F_PROCESS = 1u << 3,  /* how a process runs (transport, time-outs, files), not what it computes */
    PROC_F_ALONE = 1u << 4     /* only prints what the program was built with: no option is required with it */
};

/* The ids of the table's entries, in the table's (and --help's) order:
 * PP_<ID>, and proc_param_ids[PP_<ID>] = "<ID>" (the JSON export's "id"). */
#define PROC_PARAM_IDS(X)                                                                                  \
    /* run parameters: the experiment */                                                                   \
    X(MAP_FILE) X(MAP_NAME) X(INIT_ROBOT) X(INIT_BATCH) X(INIT_RUN) X(TRIALS) X(SEED) X(SEEDS)              \
    X(ALPHA0) X(ALPHA_DECAY) X(EPSILON0) X(EPSILON_DECAY) X(SAMPLE)                                        \
    X(GAMMA) X(SUCCESS) X(REWARD_STEP) X(REWARD_COLLISION) X(MISTIME) X(FOOTPRINT)                         \
    X(STEP_CAP) X(EVAL_EVERY) X(STOP_WHEN_CONVERGED)                                                       \
    /* process options */                                                                                  \
    X(ID) X(RUN_ID) X(LCM_URL) X(STEP_URL) X(ANSWER_URL) X(RECORDS_URL) X(PREFIX) X(PORT)            \
    X(RESEND_MS) X(TIMEOUT) X(STARTUP_TIMEOUT) X(PROGRESS) X(RECORDS_LOG) X(LIVE_HZ)                       \
    X(IDLE_TIMEOUT) X(CHECKPOINT) X(CHECKPOINT_INTERVAL) X(RESUME) X(FRESH)                    \
    X(KEY_FILE) X(INSECURE)                                                                \
    X(DROP_RATE) X(DUP_RATE) X(FAULT_SEED) X(QUIET)                                                        \
    X(JOBS) X(OUT_BATCH) X(OUT_ROMGEN) X(TRIALS_CSV) X(EVALS_CSV) X(BINS) X(NO_TRIAL_ROWS) X(GREEDY_JSON) X(POLICY_JSON) X(POLICY_LOG) X(TRACE) \
    X(STOCHASTIC) X(REGRET_TOLERANCE) X(STOCHASTIC_MAX_STATES) X(STOCHASTIC_EPISODES)                   \
    X(MAX_AGENT_BYTES) X(INFO) X(ROM_VALUES)                                                               \
    X(IMAGE) X(QEMU) X(DEVICE) X(BAUD) X(BOOT_TIMEOUT) X(SERIAL_RESEND_MS)                                   \
    X(WIRE_DROP_RATE) X(WIRE_CORRUPT_RATE) X(WIRE_NOISE_RATE) X(WIRE_FAULT_SEED)

#define PROC_PARAM_ENUM_(id) PP_##id,
typedef enum { PROC_PARAM_IDS(PROC_PARAM_ENUM_) PP_COUNT } proc_param_id_t;
#undef PROC_PARAM_ENUM_

extern const char *const proc_param_ids[PP_COUNT];

typedef struct {
    const char *name;        /* the option, without "--"; unique within each scope */
    proc_kind_t kind;
    unsigned scopes;         /* PROC_SIM | PROC_ROBOT | ... */
    unsigned flags;          /* PROC_F_* */
    double lo, hi, def;      /* PROC_REAL */
    int64_t ilo, ihi, idef;  /* PROC_INT */
    uint64_t udef;           /* PROC_U64, PROC_SEEDS */
    const char *sdef;        /* PROC_TEXT, PROC_CHOICE (NULL: none) */
    const char *choices;     /* PROC_CHOICE: "informed|uninformed" */
    size_t max_len;          /* PROC_TEXT */
    const char *metavar;     /* the argument's name in --help: "A", "FILE" */
    const char *make_var;    /* the Makefile's variable (NULL: none) */
    const char *summary_key; /* its key in summary.json (NULL: none) */
    const char *help;        /* one line */
    const char *unset_help;  /* PROC_F_UNSET: what happens without it */
} proc_param_t;

extern const proc_param_t proc_params_table[PP_COUNT];

/* "apq_sim", "apq_robot", "apq_batch", "apq_romgen", "sim-run", "apq_bridge" for one bit. */
const char *proc_scope_name(unsigned scope_bit);

/* One parsed value per entry: the default, or what the command line said. */
typedef struct {
    uint8_t given;      /* on the command line */
    double real;        /* PROC_REAL */
    int64_t i64;        /* PROC_INT */
    uint64_t u64, u64_hi; /* PROC_U64; PROC_SEEDS: the range [u64, u64_hi] */
    const char *text;   /* PROC_TEXT, PROC_CHOICE (points into argv or the table) */
    int choice;         /* PROC_CHOICE: index of the word in `choices` */
    int flag;           /* PROC_FLAG */
} proc_value_t;

typedef struct {
    unsigned scope;
    proc_value_t v[PP_COUNT];
} proc_values_t;

/* A program's narrower integer range for one entry (e.g. --sample at most
 * the build's history length); parsing and --help both use it. */
typedef struct {
    proc_param_id_t id;
    int64_t ilo, ihi;
} proc_limit_t;

typedef struct {
    unsigned scope;                 /* exactly one PROC_* bit */
    const char *prog;               /* argv[0], for messages */
    /* Prints the whole --help: its own lines around proc_params_help(). */
    void (*usage)(FILE *f, const char *prog);
    const proc_limit_t *limits;     /* may be NULL */
    size_t n_limits;
} proc_cli_t;

enum { PROC_PARSE_OK = 0, PROC_PARSE_HELP = 1, PROC_PARSE_ERROR = 2 };

/* Every entry at its default, none given; `scope` is only recorded. The
 * entries a program does not take keep their defaults after parsing too, so
 * the conversions below work for every program. */
void proc_params_defaults(unsigned scope, proc_values_t *out);

/* Defaults, then argv (getopt_long, options of cli->scope only). Returns
 * PROC_PARSE_OK; PROC_PARSE_HELP after printing --help on stdout (exit 0);
 * PROC_PARSE_ERROR after a message on stderr naming the option and, for a
 * number, its range (exit 2). Strict: a value must be a whole number of its
 * type within range; no stray arguments; required options present (unless
 * a PROC_F_ALONE option is given). */
int proc_params_parse(const proc_cli_t *cli, int argc, char **argv, proc_values_t *out);

/* The option lines of --help for `scope`, generated from the table. */
void proc_params_help(FILE *f, const proc_cli_t *cli);

/* An entry's default as text: "0.5", "2000", "informed"; "" when it has none.
 * Reals in the shortest form that reads back as the same double. */
void proc_params_default_text(const proc_param_t *p, char *buf, size_t size);
void proc_params_real_text(double v, char *buf, size_t size);

/* ---- into the cores' structs ------------------------------------------ */
/* success, footprint, rewards and the mistiming penalty (on when given). */
void proc_params_to_world(const proc_values_t *v, sim_world_params_t *out);
/* trials, step cap, evaluation period, stop rule and seed (PP_SEED; a batch
 * run sets its own seed). */
void proc_params_to_run(const proc_values_t *v, sim_run_params_t *out);
/* --stochastic: 1 with the verdict's parameters (--regret-tolerance,
 * --stochastic-max-states, --stochastic-episodes) in *out; 0 without it. */
int proc_params_to_verdict(const proc_values_t *v, sim_verdict_params_t *out);
/* The world of the table's defaults. */
void proc_params_world_defaults(sim_world_params_t *out);

/* ---- buses -------------------------------------------------------------- */
/* The buses of a robot-side process (apq_robot, apq_bridge): `url` (its
 * --lcm-url), with --step-url and --answer-url in place of the derived ones
 * when given. 0, or 2 after a message naming `prog` (the exit code). */
int proc_params_robot_buses(const proc_values_t *v, const char *url, proc_buses_t *out, const char *prog);

/* ---- a ROM built for another world ------------------------------------ */
/* The values built into a robot's ROM, or the world's (apq_types.h). */
typedef apq_rom_values_t proc_rom_t;


/* The table's entries of the ROM's values, in the order of apq_rom_values_t. */
extern const proc_param_id_t proc_rom_params[APQ_ROM_NUM_VALUES];

/* apq_rom_mismatch_text (apq_rom_text.h) with the fixes from the table: 0
 * when `rom` and `world` agree on every stated value; otherwise the number
 * of differences, each described in `why` with both values, the make
 * variable that rebuilds the ROM and the option that changes the world:
 * "the ROM was built for success 0.9 (Q16 58982) but the world has success
 * 0.8 (Q16 52429): rebuild with make SUCCESS=0.8 or run with --success 0.9". */
int proc_rom_mismatch(const proc_rom_t *rom, const proc_rom_t *world, char *why, size_t size);

#endif
