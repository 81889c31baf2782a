/* proc_params.c - the parameter table, its option parser and --help. */
#define _POSIX_C_SOURCE 200809L
#include "proc_params.h"

#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "proc_util.h"

#define SIM PROC_SIM
#define ROBOT PROC_ROBOT
#define BATCH PROC_BATCH
#define ROMGEN PROC_ROMGEN
#define SIMRUN PROC_SIMRUN
#define BRIDGE PROC_BRIDGE
#define REAL(l, h, d) .kind = PROC_REAL, .lo = (l), .hi = (h), .def = (d)
#define INT(l, h, d) .kind = PROC_INT, .ilo = (l), .ihi = (h), .idef = (d)

/* The defaults are the paper's experiment as this project runs it (README,
 * "What make sim-run does"); ranges are what the cores accept. */
const proc_param_t proc_params_table[PP_COUNT] = {
    /* ---- run parameters ---- */
    [PP_MAP_FILE] = {.name = "map", .kind = PROC_TEXT, .scopes = SIM | BATCH | ROMGEN, .flags = PROC_F_REQUIRED,
                     .metavar = "FILE", .help = "map file (see maps/)"},
    [PP_MAP_NAME] = {.name = "map", .kind = PROC_TEXT, .sdef = "5x5", .scopes = SIMRUN, .metavar = "NAME",
                     .make_var = "MAP", .summary_key = "map",
                     .help = "a map in maps/: maps/NAME.map, robot build/maps/NAME/apq_robot"},
    [PP_INIT_ROBOT] = {.name = "init", .kind = PROC_CHOICE, .choices = "informed|uninformed", .sdef = "informed",
                       .scopes = ROBOT | BRIDGE, .metavar = "MODE", .summary_key = "init",
                       .help = "Q-value initialisation: equation 6 from the ROM, or zeros"},
    [PP_INIT_BATCH] = {.name = "init", .kind = PROC_CHOICE, .choices = "informed|uninformed|both",
                       .sdef = "informed", .scopes = BATCH, .metavar = "MODE", .summary_key = "init",
                       .help = "Q-value initialisation (both: the uninformed runs first)"},
    [PP_INIT_RUN] = {.name = "init", .kind = PROC_CHOICE, .choices = "informed|uninformed|both", .sdef = "both",
                     .scopes = SIMRUN, .metavar = "MODE", .make_var = "INIT", .summary_key = "init",
                     .help = "Q-value initialisation; both = uninformed then informed, same seed"},
    [PP_TRIALS] = {.name = "trials", INT(1, 100000000, 20000), .scopes = SIM | BATCH | SIMRUN, .metavar = "N",
                   .make_var = "TRIALS", .summary_key = "trials_requested", .help = "learning trials per run"},
    [PP_SEED] = {.name = "seed", .kind = PROC_U64, .udef = 1, .scopes = SIM | ROBOT | SIMRUN | BRIDGE, .metavar = "N",
                 .make_var = "SEED", .summary_key = "seed",
                 .help = "run seed: the world's random stream; each robot derives its own from it"},
    [PP_SEEDS] = {.name = "seeds", .kind = PROC_SEEDS, .udef = 1, .scopes = BATCH, .metavar = "A[-B]",
                  .summary_key = "seed", .help = "run seed, or an inclusive range of seeds (one run each): at most 100000 seeds, the last "
                          "at most 2^64 - 2"},
    [PP_ALPHA0] = {.name = "alpha0", REAL(1.0 / 65536, 1.0, 0.5), .scopes = ROBOT | BATCH | SIMRUN | BRIDGE,
                   .metavar = "A", .make_var = "ALPHA0", .summary_key = "alpha0",
                   .help = "initial learning rate: alpha_t = alpha0 * D / (D + t), t = learning trials done"},
    [PP_ALPHA_DECAY] = {.name = "alpha-decay", INT(0, 1000000000, 2000), .scopes = ROBOT | BATCH | SIMRUN | BRIDGE,
                        .metavar = "D", .make_var = "ALPHA_DECAY", .summary_key = "alpha_decay",
                        .help = "D of the learning rate's schedule; 0 = constant"},
    [PP_EPSILON0] = {.name = "epsilon0", REAL(0.0, 1.0, 0.1), .scopes = ROBOT | BATCH | SIMRUN | BRIDGE, .metavar = "E",
                     .make_var = "EPSILON0", .summary_key = "epsilon0",
                     .help = "initial exploration probability, on the same schedule as alpha"},
    [PP_EPSILON_DECAY] = {.name = "epsilon-decay", INT(0, 1000000000, 500), .scopes = ROBOT | BATCH | SIMRUN | BRIDGE,
                          .metavar = "D", .make_var = "EPSILON_DECAY", .summary_key = "epsilon_decay",
                          .help = "D of the exploration schedule; 0 = constant"},
    /* 255: the wire's limit; a robot build allows at most its history length p. */
    [PP_SAMPLE] = {.name = "sample", INT(1, 255, 4), .scopes = ROBOT | BATCH | SIMRUN | BRIDGE, .metavar = "L",
                   .make_var = "SAMPLE", .summary_key = "sample",
                   .help = "l, the size of the Adaptive Play history sample, at most the history length p"},
    [PP_GAMMA] = {.name = "gamma", REAL(1.0 / 65536, 1.0, 0.95), .scopes = SIM | BATCH | ROMGEN | SIMRUN,
                  .flags = PROC_F_ROM, .metavar = "G", .make_var = "GAMMA", .summary_key = "gamma",
                  .help = "discount factor"},
    [PP_SUCCESS] = {.name = "success", REAL(1e-6, 1.0, 0.9), .scopes = SIM | BATCH | ROMGEN | SIMRUN,
                    .flags = PROC_F_ROM, .metavar = "P", .make_var = "SUCCESS", .summary_key = "success",
                    .help = "probability that a move succeeds (otherwise the robot stays)"},
    [PP_REWARD_STEP] = {.name = "reward-step", REAL(-100, -1e-4, -0.04), .scopes = SIM | BATCH | ROMGEN | SIMRUN,
                        .flags = PROC_F_ROM, .metavar = "R", .make_var = "REWARD_STEP", .summary_key = "reward_step",
                        .help = "reward of every action off the goal (0 at the goal)"},
    [PP_REWARD_COLLISION] = {.name = "reward-collision", REAL(-100, -1e-4, -0.1), .scopes = SIM | BATCH, .metavar = "R",
                             .summary_key = "reward_collision",
                             .help = "reward of both robots in a collision (nothing moves)"},
    /* Off unless given; -0.15 is the paper's value, held by the world while off. */
    [PP_MISTIME] = {.name = "mistime", REAL(-100, -1e-4, -0.15), .scopes = SIM | BATCH, .flags = PROC_F_UNSET,
                    .metavar = "R", .summary_key = "reward_mistime", .unset_help = "off",
                    .help = "mistiming penalty: both robots get R in the step in which one reaches its goal while "
                            "the other is still away (the paper: -0.15)"},
    [PP_FOOTPRINT] = {.name = "footprint", REAL(0.01, 0.99, 0.4), .scopes = SIM | BATCH | SIMRUN, .metavar = "F",
                      .make_var = "FOOTPRINT", .summary_key = "footprint",
                      .help = "side of a robot's square footprint, in cells"},
    [PP_STEP_CAP] = {.name = "step-cap", INT(1, 10000000, 2000), .scopes = SIM | BATCH | SIMRUN, .metavar = "N",
                     .make_var = "STEP_CAP", .summary_key = "step_cap",
                     .help = "steps after which a learning trial counts as failed"},
    [PP_EVAL_EVERY] = {.name = "eval-every", INT(1, 100000000, 50), .scopes = SIM | BATCH | SIMRUN, .metavar = "K",
                       .make_var = "EVAL_EVERY", .summary_key = "eval_every",
                       .help = "learning trials between greedy evaluations"},
    [PP_STOP_WHEN_CONVERGED] = {.name = "stop-when-converged", INT(0, 1000000, 0), .scopes = SIM | BATCH | SIMRUN,
                                .metavar = "N", .make_var = "STOP_WHEN_CONVERGED",
                                .summary_key = "stop_when_converged",
                                .help = "end after N solved evaluations in a row; 0 = run all trials"},
    /* ---- process options ---- */
    [PP_ID] = {.name = "id", INT(0, APQ_MAX_ROBOTS - 1, 0), .scopes = ROBOT | BRIDGE,
               .flags = PROC_F_PROCESS | PROC_F_REQUIRED, .metavar = "0..3",
               .help = "robot index, below the map's robot count"},
    [PP_RUN_ID] = {.name = "run-id", INT(1, INT64_MAX, 1), .scopes = SIM | ROBOT | BRIDGE, .flags = PROC_F_PROCESS,
                   .metavar = "N", .summary_key = "run_id",
                   .help = "identifier every message of the run carries (the same for all its processes)"},
    [PP_LCM_URL] = {.name = "lcm-url", .kind = PROC_TEXT, .max_len = 500, .sdef = PROC_DEFAULT_LCM_URL,
                    .scopes = SIM | ROBOT | BRIDGE, .flags = PROC_F_PROCESS, .metavar = "URL",
                    .help = "LCM URL of the run: a udpm URL with port P puts the step bus on P, the answer bus on "
                            "P+1 and the records bus on P+2; any other provider carries all three"},
    [PP_STEP_URL] = {.name = "step-url", .kind = PROC_TEXT, .max_len = 500, .scopes = SIM | ROBOT | BRIDGE,
                     .flags = PROC_F_PROCESS | PROC_F_UNSET, .metavar = "URL", .unset_help = "from --lcm-url",
                     .help = "LCM URL of the step bus (STEP: simulator to robots)"},
    [PP_ANSWER_URL] = {.name = "answer-url", .kind = PROC_TEXT, .max_len = 500, .scopes = SIM | ROBOT | BRIDGE,
                       .flags = PROC_F_PROCESS | PROC_F_UNSET, .metavar = "URL", .unset_help = "from --lcm-url",
                       .help = "LCM URL of the answer bus (ACTION and ROBOT: robots to simulator)"},
    [PP_RECORDS_URL] = {.name = "records-url", .kind = PROC_TEXT, .max_len = 500, .scopes = SIM,
                        .flags = PROC_F_PROCESS | PROC_F_UNSET, .metavar = "URL", .unset_help = "from --lcm-url",
                        .help = "LCM URL of the records bus (RUN, TRIAL, EVAL, ROBOT, SUMMARY, SAMPLE: simulator "
                                "to logs and live views)"},
    [PP_PREFIX] = {.name = "prefix", .kind = PROC_TEXT, .sdef = PROC_DEFAULT_PREFIX, .max_len = 60,
                   .scopes = SIM | ROBOT | SIMRUN | BRIDGE, .flags = PROC_F_PROCESS, .metavar = "P",
                   .help = "LCM channel prefix"},
    [PP_PORT] = {.name = "port", INT(1024, 65533, 7667), .scopes = SIMRUN, .flags = PROC_F_PROCESS,
                 .metavar = "PORT", .make_var = "PORT",
                 .help = "UDP port P of the LCM URL udpm://239.255.76.67:P?ttl=0: the step bus on P, the answer "
                         "bus on P+1, the records bus on P+2"},
    /* Unset: the adaptive timer (sim/sim_session.h, sim/sim_rto.h), whose RTO before a sample is 5 ms too. */
    [PP_RESEND_MS] = {.name = "resend-ms", REAL(0.05, 60000, 5), .scopes = SIM, .flags = PROC_F_PROCESS | PROC_F_UNSET,
                      .metavar = "MS",
                      .unset_help = "adaptive: each robot's round trip measured (RFC 6298: SRTT + 4 RTTVAR, 0.15 ms "
                                    "to 1 s or a fiftieth of --timeout, doubled on a timeout), the step re-sent when the "
                                    "slowest robot still waiting is due",
                      .help = "re-send an unanswered step every MS milliseconds, a fixed interval"},
    [PP_TIMEOUT] = {.name = "timeout", REAL(0.1, 86400, 5), .scopes = SIM, .flags = PROC_F_PROCESS, .metavar = "S",
                    .help = "a robot silent this long ends the run (exit 3)"},
    [PP_STARTUP_TIMEOUT] = {.name = "startup-timeout", REAL(0.1, 86400, 30), .scopes = SIM,
                            .flags = PROC_F_PROCESS, .metavar = "S",
                            .help = "how long to wait for the robots' first answer"},
    [PP_PROGRESS] = {.name = "progress", REAL(0, 86400, 2), .scopes = SIM, .flags = PROC_F_PROCESS, .metavar = "S",
                     .help = "a progress line every S seconds; 0 = none"},
    [PP_RECORDS_LOG] = {.name = "records-log", .kind = PROC_TEXT, .max_len = 500, .scopes = SIM,
                        .flags = PROC_F_PROCESS | PROC_F_UNSET, .metavar = "FILE",
                        .unset_help = "none, the records only on the records bus",
                        .help = "write the run's records (RUN, TRIAL, EVAL, ROBOT, SUMMARY, SAMPLE) into the LCM "
                                "event log FILE (replaced), each one flushed to the kernel before the run goes on "
                                "and the file fsynced at the end"},
    [PP_LIVE_HZ] = {.name = "live-hz", REAL(0, 100, 4), .scopes = SIM, .flags = PROC_F_PROCESS, .metavar = "HZ",
                    .help = "SAMPLE snapshots for live views per second, on the records bus, on a timer "
                            "(never per step); 0 = none"},
    [PP_IDLE_TIMEOUT] = {.name = "idle-timeout", REAL(0.1, 86400, 30), .scopes = ROBOT | BRIDGE,
                         .flags = PROC_F_PROCESS, .metavar = "S",
                         .help = "give up after S seconds without a step (exit 3)"},
    [PP_CHECKPOINT] = {.name = "checkpoint", .kind = PROC_TEXT, .max_len = 500, .scopes = ROBOT,
                       .flags = PROC_F_PROCESS | PROC_F_UNSET, .metavar = "FILE", .unset_help = "none",
                       .help = "keep the learning state in FILE (and every step in FILE.journal), as on flash; an "
                               "existing FILE needs --resume or --fresh"},
    [PP_CHECKPOINT_INTERVAL] = {.name = "checkpoint-interval", REAL(0.01, 86400, 5), .scopes = ROBOT,
                                .flags = PROC_F_PROCESS, .metavar = "S",
                                .help = "seconds between checkpoints (also at exit and on a signal)"},
    [PP_RESUME] = {.name = "resume", .kind = PROC_FLAG, .scopes = ROBOT, .flags = PROC_F_PROCESS,
                   .help = "start from the checkpoint FILE and its journal instead of the initial state"},
    /* Without --resume or --fresh, an existing FILE is refused (exit 2): a restart that forgot --resume
     * would otherwise overwrite the saved state within a second. */
    [PP_FRESH] = {.name = "fresh", .kind = PROC_FLAG, .scopes = ROBOT, .flags = PROC_F_PROCESS,
                  .help = "start from the initial state although the checkpoint FILE exists: FILE (and its journal) "
                          "is first renamed to FILE.old-YYYYMMDDTHHMMSSZ, the UTC time (resumable from there), never "
                          "deleted; without --resume or --fresh an existing FILE is refused (exit 2)"},
    /* Signed messages (firmware/apq_sig.h, proc/proc_key.h): without a key a
     * process must be told --insecure, so an unsigned run is never an accident. */
    [PP_KEY_FILE] = {.name = "key-file", .kind = PROC_TEXT, .max_len = 500, .scopes = SIM | ROBOT | BRIDGE,
                     .flags = PROC_F_PROCESS | PROC_F_UNSET, .metavar = "FILE",
                     .unset_help = "none: refused unless --insecure",
                     .help = "the run's key: a file of exactly 32 bytes, or of 64 hex digits (and a newline), not "
                             "readable or writable by group or others; every message sent is signed with it and "
                             "every message received must be (drops counted in the ROBOT and RUN records)"},
    [PP_INSECURE] = {.name = "insecure", .kind = PROC_FLAG, .scopes = SIM | ROBOT | BRIDGE, .flags = PROC_F_PROCESS,
                     .help = "accept unsigned messages (without --key-file: sign nothing); bad MACs and replays "
                             "are still dropped"},
    [PP_DROP_RATE] = {.name = "drop-rate", REAL(0.0, 0.9, 0.0), .scopes = SIM | ROBOT | BRIDGE, .flags = PROC_F_PROCESS,
                      .metavar = "P", .help = "drop each protocol message sent or received with probability P"},
    [PP_DUP_RATE] = {.name = "dup-rate", REAL(0.0, 0.9, 0.0), .scopes = SIM | ROBOT | BRIDGE, .flags = PROC_F_PROCESS,
                     .metavar = "P", .help = "deliver each protocol message twice with probability P"},
    [PP_FAULT_SEED] = {.name = "fault-seed", .kind = PROC_U64, .udef = 1, .scopes = SIM | ROBOT | BRIDGE,
                       .flags = PROC_F_PROCESS, .metavar = "N", .help = "seed of the fault stream"},
    [PP_QUIET] = {.name = "quiet", .kind = PROC_FLAG, .scopes = ROBOT | BRIDGE, .flags = PROC_F_PROCESS,
                  .help = "no start and end lines on stderr"},
    [PP_JOBS] = {.name = "jobs", INT(1, 256, 0), .scopes = BATCH, .flags = PROC_F_PROCESS | PROC_F_UNSET,
                 .metavar = "N", .unset_help = "the number of cores", .help = "worker processes"},
    [PP_OUT_BATCH] = {.name = "out", .kind = PROC_TEXT, .scopes = BATCH, .flags = PROC_F_PROCESS | PROC_F_UNSET,
                      .metavar = "DIR", .unset_help = "result lines only",
                      .help = "write DIR/<init>_s<seed>_trials.csv, _evals.csv and DIR/summary.json"},
    [PP_OUT_ROMGEN] = {.name = "out", .kind = PROC_TEXT, .scopes = ROMGEN,
                       .flags = PROC_F_PROCESS | PROC_F_UNSET, .metavar = "DIR",
                       .unset_help = "required, but with --info",
                       .help = "write DIR/apq_map_config.h and DIR/apq_rom.c"},
    [PP_TRIALS_CSV] = {.name = "trials-csv", .kind = PROC_TEXT, .scopes = BATCH,
                       .flags = PROC_F_PROCESS | PROC_F_UNSET, .metavar = "F", .unset_help = "none",
                       .help = "write the per-trial table of the last run to F"},
    [PP_EVALS_CSV] = {.name = "evals-csv", .kind = PROC_TEXT, .scopes = BATCH,
                      .flags = PROC_F_PROCESS | PROC_F_UNSET, .metavar = "F", .unset_help = "none",
                      .help = "write the evaluations of the last run to F"},
    [PP_BINS] = {.name = "bins", INT(1, 1000, 0), .scopes = BATCH, .flags = PROC_F_PROCESS | PROC_F_UNSET,
                 .metavar = "N", .unset_help = "none",
                 .help = "with --out: also DIR/<init>_s<seed>_bins.csv, the learning trials in log-spaced bins "
                         "(N a decade): mean length, successes, states explored"},
    [PP_NO_TRIAL_ROWS] = {.name = "no-trial-rows", .kind = PROC_FLAG, .scopes = BATCH, .flags = PROC_F_PROCESS,
                          .help = "with --out: no per-trial table (summary.json says trials_csv null)"},
    [PP_GREEDY_JSON] = {.name = "greedy-json", .kind = PROC_FLAG, .scopes = BATCH, .flags = PROC_F_PROCESS,
                        .help = "with --out: also DIR/<init>_s<seed>_greedy.json, the greedy joint trajectory of "
                                "the learned policies from the starts (every move succeeds, as in an evaluation) "
                                "and the same with one move of one robot failing, at each step; each step with "
                                "both robots' expected utility of each action (Q against the whole history)"},
    [PP_MAX_AGENT_BYTES] = {.name = "max-agent-bytes", .kind = PROC_TEXT, .scopes = ROMGEN,
                            .flags = PROC_F_PROCESS | PROC_F_UNSET, .max_len = 24, .metavar = "N",
                            .unset_help = "no limit",
                            .help = "refuse (exit 2, nothing written) a map whose robot's dense agent (32-bit joint "
                                    "Q table and histories) needs more than N bytes; N may end in K, M or G"},
    [PP_INFO] = {.name = "info", .kind = PROC_FLAG, .scopes = ROMGEN, .flags = PROC_F_PROCESS,
                 .help = "only print the map's name, sizes and agent bytes (and fits=yes|no with "
                         "--max-agent-bytes) on one line"},
    /* The host tools ask the build this (sim-run's check of the robots' ROM). */
    [PP_ROM_VALUES] = {.name = "rom-values", .kind = PROC_FLAG, .scopes = BATCH, .flags = PROC_F_PROCESS | PROC_F_ALONE,
                       .help = "only print what this build's ROM was made for, on one line: map=NAME "
                               "map_hash=0xHHHHHHHH gamma_q16=G success_q16=P reward_step_q16=R (Q16.16 integers)"},
    /* apq_bridge's serial line (firmware/host/bridge_main.c): --image or --device */
    [PP_IMAGE] = {.name = "image", .kind = PROC_TEXT, .scopes = BRIDGE, .flags = PROC_F_PROCESS | PROC_F_UNSET,
                  .metavar = "ELF", .unset_help = "none, then --device",
                  .help = "robot image to run under QEMU (build/arm/<map>/apq_robot_uart.elf)"},
    [PP_QEMU] = {.name = "qemu", .kind = PROC_TEXT, .sdef = "qemu-system-arm", .scopes = BRIDGE,
                 .flags = PROC_F_PROCESS, .metavar = "PROG",
                 .help = "QEMU system emulator (a name is looked up in PATH)"},
    [PP_DEVICE] = {.name = "device", .kind = PROC_TEXT, .scopes = BRIDGE, .flags = PROC_F_PROCESS | PROC_F_UNSET,
                   .metavar = "TTY", .unset_help = "none, then --image",
                   .help = "a board on a serial device instead of QEMU (e.g. /dev/ttyUSB0)"},
    [PP_BAUD] = {.name = "baud", INT(9600, 921600, 115200), .scopes = BRIDGE, .flags = PROC_F_PROCESS,
                 .metavar = "N", .help = "baud rate of --device (the image runs at the default)"},
    [PP_BOOT_TIMEOUT] = {.name = "boot-timeout", REAL(0.1, 600, 10), .scopes = BRIDGE, .flags = PROC_F_PROCESS,
                         .metavar = "S", .help = "seconds for the image to answer its configuration"},
    [PP_SERIAL_RESEND_MS] = {.name = "serial-resend-ms", REAL(0.1, 60000, 20), .scopes = BRIDGE,
                             .flags = PROC_F_PROCESS, .metavar = "MS",
                             .help = "send the step in flight again after MS ms without an answer"},
    [PP_WIRE_DROP_RATE] = {.name = "wire-drop-rate", REAL(0.0, 0.5, 0.0), .scopes = BRIDGE, .flags = PROC_F_PROCESS,
                           .metavar = "P", .help = "drop each byte on the line with probability P (both ways)"},
    [PP_WIRE_CORRUPT_RATE] = {.name = "wire-corrupt-rate", REAL(0.0, 0.5, 0.0), .scopes = BRIDGE,
                              .flags = PROC_F_PROCESS, .metavar = "P",
                              .help = "flip bits of each byte with probability P"},
    [PP_WIRE_NOISE_RATE] = {.name = "wire-noise-rate", REAL(0.0, 0.5, 0.0), .scopes = BRIDGE,
                            .flags = PROC_F_PROCESS, .metavar = "P",
                            .help = "insert a random byte after each byte with probability P"},
    [PP_WIRE_FAULT_SEED] = {.name = "wire-fault-seed", .kind = PROC_U64, .udef = 1, .scopes = BRIDGE,
                            .flags = PROC_F_PROCESS, .metavar = "N", .help = "seed of the line's fault streams"},
    [PP_POLICY_JSON] = {.name = "policy-json", .kind = PROC_FLAG, .scopes = BATCH, .flags = PROC_F_PROCESS,
                        .help = "with --out: also DIR/<init>_s<seed>_policy.json, the learned greedy policies: the "
                                "final evaluation as the simulator runs it (from the starts, every move succeeds, "
                                "until both arrive or the evaluation cap), each robot's greedy move in every cell "
                                "with the other robot at its start, the map's joint optimum and the Q checksums"},
    [PP_POLICY_LOG] = {.name = "policy-log", .kind = PROC_TEXT, .max_len = 500, .scopes = SIM | BATCH,
                       .flags = PROC_F_PROCESS | PROC_F_UNSET, .metavar = "FILE", .unset_help = "none",
                       .help = "after every evaluation, both robots' greedy action in every joint state (both on "
                               "distinct free cells) into FILE (replaced), one line an evaluation with its FNV-1a "
                               "hash; apq_sim asks the robots with policy query steps (the learning stays as "
                               "without), apq_batch asks its agents (the last run's)"},
    [PP_TRACE] = {.name = "trace", .kind = PROC_TEXT, .max_len = 500, .scopes = BATCH,
                  .flags = PROC_F_PROCESS | PROC_F_UNSET, .metavar = "FILE", .unset_help = "none",
                  .help = "every world step of the last run into FILE (CSV, replaced): trial, mode, step, each "
                          "robot's action, its cell after the step and its Q16.16 reward, collided; the actions "
                          "replayed through apq_tools.env give the same cells and rewards"},
    /* The stochastic verdict (issue 16; sim/sim_verdict.h): off by default, so
     * a run without it writes what it wrote before, byte for byte. The
     * evaluator's defaults are sim_game_default_params' (test_params checks). */
    [PP_STOCHASTIC] = {.name = "stochastic", .kind = PROC_FLAG, .scopes = SIM | BATCH, .flags = PROC_F_PROCESS,
                       .help = "also judge the learned policy in the real (stochastic) team game: V* of the map "
                               "by heuristic search at the run's start, and after every evaluation the greedy "
                               "joint policy's value per robot and summed, its regret V*(start) - V(start) and "
                               "each robot's Nash epsilon, exact or Monte Carlo (new columns of the evaluations, "
                               "fields of EVAL, summary.json's \"stochastic\"); apq_sim asks the robots with "
                               "policy query steps (the learning stays as without)"},
    [PP_REGRET_TOLERANCE] = {.name = "regret-tolerance", REAL(1e-9, 100, 0.01), .scopes = SIM | BATCH,
                             .flags = PROC_F_PROCESS, .metavar = "T",
                             .help = "with --stochastic: an evaluation is optimal under the stochastic verdict "
                                     "when its regret is at most T; 0.01 is a quarter of one step's reward "
                                     "(-0.04), valued at the start: a step one robot wastes within its first 27 "
                                     "moves costs more (0.04 x 0.95^t)"},
    [PP_STOCHASTIC_MAX_STATES] = {.name = "stochastic-max-states", INT(1, 100000000, 1000000), .scopes = SIM | BATCH,
                                  .flags = PROC_F_PROCESS, .metavar = "N",
                                  .help = "with --stochastic: the most joint states the solve, an exact evaluation "
                                          "or a best response may hold; an evaluation over it is Monte Carlo"},
    [PP_STOCHASTIC_EPISODES] = {.name = "stochastic-episodes", INT(2, 100000000, 10000), .scopes = SIM | BATCH,
                                .flags = PROC_F_PROCESS, .metavar = "N",
                                .help = "with --stochastic: Monte Carlo episodes of an evaluation over "
                                        "--stochastic-max-states (its own random stream, never the run's)"},
};

#define PROC_PARAM_NAME_(id) #id,
const char *const proc_param_ids[PP_COUNT] = {PROC_PARAM_IDS(PROC_PARAM_NAME_)};
#undef PROC_PARAM_NAME_

const char *proc_scope_name(unsigned scope_bit)
{
    switch (scope_bit) {
    case PROC_SIM: return "apq_sim";
    case PROC_ROBOT: return "apq_robot";
    case PROC_BATCH: return "apq_batch";
    case PROC_ROMGEN: return "apq_romgen";
    case PROC_SIMRUN: return "sim-run";
    case PROC_BRIDGE: return "apq_bridge";
    default: return "?";
    }
}

/* The n-th word of a "a|b|c" list into buf; 0 when there is none. */
static int choice_word(const char *choices, int n, char *buf, size_t size)
{
    const char *s = choices;
    for (int i = 0; i < n; i++) {
        s = strchr(s, '|');
        if (!s) { return 0; }
        s++;
    }
    size_t len = strcspn(s, "|");
    if (len + 1 > size) { return 0; }
    memcpy(buf, s, len);
    buf[len] = '\0';
    return 1;
}

static int choice_index(const char *choices, const char *word)
{
    char w[64];
    for (int i = 0; choice_word(choices, i, w, sizeof w); i++) {
        if (strcmp(w, word) == 0) { return i; }
    }
    return -1;
}

/* Plain notation when some precision reads back exactly ("30", not "3e+01"),
 * else the shortest exponent form ("1.52587890625e-05"). */
void proc_params_real_text(double v, char *buf, size_t size)
{
    for (int plain = 1; plain >= 0; plain--) {
        for (int prec = 1; prec <= 17; prec++) {
            snprintf(buf, size, "%.*g", prec, v);
            if (strtod(buf, NULL) == v && (!plain || !strchr(buf, 'e'))) { return; }
        }
    }
}

void proc_params_default_text(const proc_param_t *p, char *buf, size_t size)
{
    buf[0] = '\0';
    if (p->flags & (PROC_F_REQUIRED | PROC_F_UNSET)) { return; }
    switch (p->kind) {
    case PROC_REAL: proc_params_real_text(p->def, buf, size); break;
    case PROC_INT: snprintf(buf, size, "%" PRId64, p->idef); break;
    case PROC_U64: case PROC_SEEDS: snprintf(buf, size, "%" PRIu64, p->udef); break;
    case PROC_TEXT: case PROC_CHOICE: snprintf(buf, size, "%s", p->sdef ? p->sdef : ""); break;
    case PROC_FLAG: break;
    }
}

void proc_params_defaults(unsigned scope, proc_values_t *out)
{
    memset(out, 0, sizeof *out);
    out->scope = scope;
    for (int i = 0; i < PP_COUNT; i++) {
        const proc_param_t *p = &proc_params_table[i];
        proc_value_t *v = &out->v[i];
        v->real = p->def;
        v->i64 = p->idef;
        v->u64 = v->u64_hi = p->udef;
        v->text = p->sdef;
        v->choice = p->kind == PROC_CHOICE && p->sdef ? choice_index(p->choices, p->sdef) : 0;
    }
}

static void int_range(const proc_cli_t *cli, int id, int64_t *lo, int64_t *hi)
{
    *lo = proc_params_table[id].ilo;
    *hi = proc_params_table[id].ihi;
    for (size_t k = 0; cli->limits && k < cli->n_limits; k++) {
        if ((int)cli->limits[k].id == id) {
            *lo = cli->limits[k].ilo;
            *hi = cli->limits[k].ihi;
        }
    }
}

/* "a, b or c" for a message. */
static void choice_list(const char *choices, char *buf, size_t size)
{
    char w[64];
    size_t n = 0;
    int count = 0;
    while (choice_word(choices, count, w, sizeof w)) { count++; }
    buf[0] = '\0';
    for (int i = 0; i < count && choice_word(choices, i, w, sizeof w); i++) {
        const char *sep = i == 0 ? "" : i == count - 1 ? " or " : ", ";
        int k = snprintf(buf + n, size - n, "%s%s", sep, w);
        if (k < 0 || (size_t)k >= size - n) { break; }
        n += (size_t)k;
    }
}

/* A range's end one below 2^64, so that "every seed up to the end" has a seed after it to stop at. */
static int seeds_end_ok(const char *prog, const char *opt, const char *text, const proc_value_t *v)
{
    if (v->u64_hi == UINT64_MAX) {
        fprintf(stderr, "%s: --%s %s: the last seed may be at most %" PRIu64 " (2^64 - 2)\n", prog, opt, text,
                UINT64_MAX - 1);
        return 0;
    }
    return 1;
}

static int parse_seeds(const char *prog, const char *opt, const char *text, proc_value_t *v)
{
    char lo_text[64];
    const char *dash = strchr(text, '-');
    if (!dash) {
        if (!proc_parse_u64(prog, opt, text, &v->u64)) { return 0; }
        v->u64_hi = v->u64;
        return seeds_end_ok(prog, opt, text, v);
    }
    size_t len = (size_t)(dash - text);
    if (len >= sizeof lo_text) {
        fprintf(stderr, "%s: --%s expects a non-negative integer, got '%s'\n", prog, opt, text);
        return 0;
    }
    memcpy(lo_text, text, len);
    lo_text[len] = '\0';
    if (!proc_parse_u64(prog, opt, lo_text, &v->u64) || !proc_parse_u64(prog, opt, dash + 1, &v->u64_hi)) {
        return 0;
    }
    if (v->u64_hi < v->u64 || v->u64_hi - v->u64 >= 100000) {
        fprintf(stderr, "%s: --%s %s: a range A-B must hold 1 to 100000 seeds (A <= B)\n", prog, opt, text);
        return 0;
    }
    return seeds_end_ok(prog, opt, text, v);
}

static int parse_one(const proc_cli_t *cli, int id, const char *arg, proc_value_t *v)
{
    const proc_param_t *p = &proc_params_table[id];
    const char *prog = cli->prog;
    switch (p->kind) {
    case PROC_REAL: return proc_parse_double(prog, p->name, arg, p->lo, p->hi, &v->real);
    case PROC_INT: {
        int64_t lo, hi;
        int_range(cli, id, &lo, &hi);
        return proc_parse_i64(prog, p->name, arg, lo, hi, &v->i64);
    }
    case PROC_U64: return proc_parse_u64(prog, p->name, arg, &v->u64);
    case PROC_SEEDS: return parse_seeds(prog, p->name, arg, v);
    case PROC_TEXT:
        if (p->max_len && strlen(arg) > p->max_len) {
            fprintf(stderr, "%s: --%s is longer than %zu characters\n", prog, p->name, p->max_len);
            return 0;
        }
        v->text = arg;
        return 1;
    case PROC_CHOICE: {
        int k = choice_index(p->choices, arg);
        if (k < 0) {
            char list[200];
            choice_list(p->choices, list, sizeof list);
            fprintf(stderr, "%s: --%s expects %s, got '%s'\n", prog, p->name, list, arg);
            return 0;
        }
        v->choice = k;
        v->text = arg;
        return 1;
    }
    case PROC_FLAG: v->flag = 1; return 1;
    }
    return 0;
}

int proc_params_parse(const proc_cli_t *cli, int argc, char **argv, proc_values_t *out)
{
    proc_params_defaults(cli->scope, out);
    static struct option opts[PP_COUNT + 2];
    int n = 0;
    for (int i = 0; i < PP_COUNT; i++) {
        const proc_param_t *p = &proc_params_table[i];
        if (!(p->scopes & cli->scope)) { continue; }
        opts[n++] = (struct option){p->name, p->kind == PROC_FLAG ? no_argument : required_argument, NULL, 256 + i};
    }
    opts[n++] = (struct option){"help", no_argument, NULL, 'h'};
    opts[n] = (struct option){NULL, 0, NULL, 0};
    optind = 0; /* GNU getopt: a fresh scan (the tests parse several command lines) */
    int c, ok = 1;
    while (ok && (c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        if (c == 'h') {
            cli->usage(stdout, cli->prog);
            return PROC_PARSE_HELP;
        }
        if (c < 256 || c >= 256 + PP_COUNT) { ok = 0; break; } /* getopt said why */
        ok = parse_one(cli, c - 256, optarg, &out->v[c - 256]);
        out->v[c - 256].given = 1;
    }
    if (!ok) {
        fprintf(stderr, "Try '%s --help'.\n", cli->prog);
        return PROC_PARSE_ERROR;
    }
    if (optind != argc) {
        fprintf(stderr, "%s: unexpected argument '%s'\n", cli->prog, argv[optind]);
        return PROC_PARSE_ERROR;
    }
    for (int i = 0; i < PP_COUNT; i++) {
        if ((proc_params_table[i].flags & PROC_F_ALONE) && out->v[i].given) { return PROC_PARSE_OK; }
    }
    for (int i = 0; i < PP_COUNT; i++) {
        const proc_param_t *p = &proc_params_table[i];
        if ((p->scopes & cli->scope) && (p->flags & PROC_F_REQUIRED) && !out->v[i].given) {
            fprintf(stderr, "%s: --%s %s is required\n", cli->prog, p->name, p->metavar);
            return PROC_PARSE_ERROR;
        }
    }
    return PROC_PARSE_OK;
}

/* ---- --help ------------------------------------------------------------ */
#define HELP_COLUMN 28
#define HELP_WIDTH 100

/* Words of `text` from column `col` on, wrapped at HELP_WIDTH, continuation
 * lines indented to HELP_COLUMN. */
static void wrap(FILE *f, int col, const char *text)
{
    const char *s = text;
    while (*s) {
        size_t len = strcspn(s, " ");
        if (col > HELP_COLUMN && col + 1 + (int)len > HELP_WIDTH) {
            fprintf(f, "\n%*s", HELP_COLUMN, "");
            col = HELP_COLUMN;
        } else if (col > HELP_COLUMN) {
            fputc(' ', f);
            col++;
        }
        fwrite(s, 1, len, f);
        col += (int)len;
        s += len;
        while (*s == ' ') { s++; }
    }
    fputc('\n', f);
}

static void help_line(FILE *f, const proc_cli_t *cli, int id)
{
    const proc_param_t *p = &proc_params_table[id];
    char head[128], text[1400], def[128], range[256] = "";
    if (p->kind == PROC_FLAG) { snprintf(head, sizeof head, "  --%s", p->name); }
    else { snprintf(head, sizeof head, "  --%s %s", p->name, p->metavar); }
    if (p->kind == PROC_REAL) {
        char lo[40], hi[40];
        snprintf(lo, sizeof lo, "%g", p->lo);
        snprintf(hi, sizeof hi, "%g", p->hi);
        snprintf(range, sizeof range, "; [%s, %s]", lo, hi);
    } else if (p->kind == PROC_INT) {
        int64_t lo, hi;
        int_range(cli, id, &lo, &hi);
        snprintf(range, sizeof range, "; %" PRId64 "..%" PRId64, lo, hi);
    } else if (p->kind == PROC_CHOICE) {
        char list[200];
        choice_list(p->choices, list, sizeof list);
        snprintf(range, sizeof range, "; %s", list);
    }
    proc_params_default_text(p, def, sizeof def);
    const char *rom = p->flags & PROC_F_ROM ? "; built into the ROM" : "";
    if (p->flags & PROC_F_REQUIRED) {
        snprintf(text, sizeof text, "%s%s%s (required)", p->help, range, rom);
    } else if (p->flags & PROC_F_UNSET) {
        snprintf(text, sizeof text, "%s%s%s (default: %s)", p->help, range, rom, p->unset_help);
    } else if (p->kind == PROC_FLAG) {
        snprintf(text, sizeof text, "%s", p->help);
    } else {
        snprintf(text, sizeof text, "%s%s%s (default %s)", p->help, range, rom, def);
    }
    int col = (int)strlen(head);
    fputs(head, f);
    if (col >= HELP_COLUMN) {
        fprintf(f, "\n%*s", HELP_COLUMN, "");
    } else {
        fprintf(f, "%*s", HELP_COLUMN - col, "");
    }
    wrap(f, HELP_COLUMN, text);
}

void proc_params_help(FILE *f, const proc_cli_t *cli)
{
    for (int section = 0; section < 2; section++) {
        int any = 0;
        for (int i = 0; i < PP_COUNT; i++) {
            const proc_param_t *p = &proc_params_table[i];
            if (!(p->scopes & cli->scope) || ((p->flags & PROC_F_PROCESS) != 0) != section) { continue; }
            if (!any) { fprintf(f, section ? "process options:\n" : "run parameters:\n"); }
            any = 1;
            help_line(f, cli, i);
        }
    }
    fprintf(f, "  --help                    this text\n");
}

/* ---- conversions ------------------------------------------------------- */
void proc_params_to_world(const proc_values_t *v, sim_world_params_t *out)
{
    out->success_prob = v->v[PP_SUCCESS].real;
    out->footprint = v->v[PP_FOOTPRINT].real;
    out->reward_step = v->v[PP_REWARD_STEP].real;
    out->reward_collision = v->v[PP_REWARD_COLLISION].real;
    out->mistime_enabled = v->v[PP_MISTIME].given;
    out->reward_mistime = v->v[PP_MISTIME].real;
}

void proc_params_to_run(const proc_values_t *v, sim_run_params_t *out)
{
    out->trials = (uint32_t)v->v[PP_TRIALS].i64;
    out->step_cap = (uint32_t)v->v[PP_STEP_CAP].i64;
    out->eval_every = (uint32_t)v->v[PP_EVAL_EVERY].i64;
    out->stop_when_converged = (uint32_t)v->v[PP_STOP_WHEN_CONVERGED].i64;
    out->seed = v->v[PP_SEED].u64;
}

int proc_params_to_verdict(const proc_values_t *v, sim_verdict_params_t *out)
{
    out->tolerance = v->v[PP_REGRET_TOLERANCE].real;
    out->max_states = (uint32_t)v->v[PP_STOCHASTIC_MAX_STATES].i64;
    out->mc_episodes = (uint32_t)v->v[PP_STOCHASTIC_EPISODES].i64;
    return v->v[PP_STOCHASTIC].flag;
}

void proc_params_world_defaults(sim_world_params_t *out)
{
    proc_values_t v;
    proc_params_defaults(0, &v);
    proc_params_to_world(&v, out);
}

/* ---- buses ---------------------------------------------------------------- */
int proc_params_robot_buses(const proc_values_t *v, const char *url, proc_buses_t *out, const char *prog)
{
    const char *const override[PROC_NUM_BUSES] = {v->v[PP_STEP_URL].given ? v->v[PP_STEP_URL].text : NULL,
                                                  v->v[PP_ANSWER_URL].given ? v->v[PP_ANSWER_URL].text : NULL, NULL};
    char why[600];
    if (proc_buses_derive(url, override, out, why, sizeof why) != 0) {
        fprintf(stderr, "%s: %s\n", prog, why);
        return 2;
    }
    return 0;
}

/* ---- ROM against world ------------------------------------------------- */
const proc_param_id_t proc_rom_params[APQ_ROM_NUM_VALUES] = {PP_GAMMA, PP_SUCCESS, PP_REWARD_STEP};

int proc_rom_mismatch(const proc_rom_t *rom, const proc_rom_t *world, char *why, size_t size)
{
    apq_rom_fix_t fix[APQ_ROM_NUM_VALUES];
    for (int i = 0; i < APQ_ROM_NUM_VALUES; i++) {
        const proc_param_t *p = &proc_params_table[proc_rom_params[i]];
        fix[i] = (apq_rom_fix_t){p->make_var, p->name};
    }
    return apq_rom_mismatch_text(rom, world, fix, why, size);
}
