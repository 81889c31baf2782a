/* robot_lcm.h - a robot's half of the LCM run, for every robot process.
 *
 * The host robot (port_lcm.c under robot_main.c) and the serial bridge
 * (bridge_main.c) join the run through this one module: the steps heard on
 * the step bus (<prefix>STEP) are decoded and filtered here (another run's
 * are dropped and counted; another map's, another robot count's, or a new
 * step whose world has other ROM values than the robot's, end the robot
 * with exit 2), the hellos
 * and answers go out on <prefix>ACTION and the final account on
 * <prefix>ROBOT, both on the answer bus, with the run id, the robot id and
 * the robot's ROM values, each message subject to --drop-rate/--dup-rate
 * (proc_fault.h). It holds no agent and links no map: the caller says
 * which seq it answered last and what its account is.
 *
 * Signed messages (proc/proc_key.h, firmware/apq_sig.h): with the run's key
 * every ACTION and ROBOT message is signed as sender robot_id (each copy
 * proc_fault makes is the same bytes) and every step must be signed by the
 * simulator (sender APQ_SIG_SENDER_SIM) with a counter above the last one:
 * others are dropped and counted (the ROBOT record states the counts). A
 * robot that has taken no valid step yet and heard ROBOT_LCM_SIG_START_N
 * unsigned or bad-MAC steps, the first ROBOT_LCM_SIG_START_S ago, ends with
 * exit 2 and says why: the simulator is not keyed, or has another key (the
 * wait, longer than the simulator's SIM_SIG_START_S, lets the simulator hear
 * the robot's hellos and refuse it first, naming it). Once a valid step
 * came, forgeries are only counted; before, a forger on the network sending
 * unverifiable steps for ROBOT_LCM_SIG_START_S before the simulator's first
 * can stop a waiting robot (a denial of service, as a flood is) but never
 * make it learn anything. */
#ifndef ROBOT_LCM_H
#define ROBOT_LCM_H

#include <stdint.h>

#include <lcm/lcm.h>

#include "apq_step_t.h"
#include "apq_types.h"
#include "proc_fault.h"
#include "proc_key.h"
#include "proc_util.h"

/* The unverifiable steps before the first valid one that end the robot (see above). */
#define ROBOT_LCM_SIG_START_N 3
#define ROBOT_LCM_SIG_START_S 2.0

typedef struct {
    /* Set by the caller before robot_lcm_open. */
    char who[160];            /* the start of its messages: "robot 0", "apq_bridge: robot 1" */
    int64_t run_id;
    uint8_t robot_id;
    uint32_t map_hash;        /* of the map the robot was built for */
    uint8_t num_robots;       /* the robots of a run it can join (its map build's); another count ends it */
    char built_for[160];      /* "this robot was built for map '5x5'": for another map's step */
    const char *rebuild;      /* and what to do about it */
    apq_rom_values_t rom;     /* stated in every action_t; each new step's world must agree */
    proc_fault_t fault_tx, fault_rx;
    uint64_t *dropped_undecodable, *dropped_foreign; /* the caller's counters (a host robot checkpoints them) */
    proc_sig_t sig;           /* proc_sig_from_options; robot_lcm_open starts it as sender robot_id */
    /* The module's. */
    lcm_t *lcm[PROC_NUM_BUSES]; /* the step bus (subscribed) and the answer bus (publish only) */
    char ch_step[96], ch_action[96], ch_robot[96];
    apq_step_t pending[2];    /* the copies of the last step message heard (fault_rx may double it) */
    int n_pending, next_pending;
    int got_step;             /* a step of the run was taken: no more hellos */
    int shutdown_seen;        /* the final account is out */
    int fatal;                /* the exit status that ends the robot, 0 while it runs */
    int refused_rom;          /* the world differs from the ROM: say so in hellos before leaving */
    double last_message, last_hello;
    /* Steps of the run the link will drop as out of sequence (neither the last answered nor the next):
     * said on stderr at most every 2 s (a fresh robot on a running simulator, an old run on the bus). */
    uint64_t oos_total, oos_unsaid;
    int64_t oos_expected, oos_lo, oos_hi; /* of the unsaid ones */
    double oos_said;
    double first_bad_step;    /* when the first unverifiable step came before a valid one (0: none) */
} robot_lcm_t;

/* A robot's final account, as <prefix>ROBOT states it (apq_robot_report_t
 * without what this module knows: the run, the robot, its drop counters). */
typedef struct {
    int64_t seq;              /* of the SHUTDOWN step */
    uint32_t q_checksum;
    uint64_t updates, steps_answered, duplicates, dropped_stale; /* stale, future or refused steps */
    uint8_t informed, history_len, sample_len;
    int32_t alpha0_q16, epsilon0_q16, gamma_q16;
    uint32_t alpha_decay_trials, epsilon_decay_trials;
    uint64_t seed;
    int8_t store;             /* APQ_ROBOT_REPORT_T_STORE_* */
    uint32_t store_capacity, store_used;
    uint64_t skipped_updates, agent_bytes;
    uint32_t value_capacity, values_used; /* STORE_VALUES's, else 0 */
    /* A bridge: the signature counts of the serial link's two receivers (the
     * image's, from its REPORT, and the bridge's own), by apq_sig_verdict_t
     * (APQ_SIG_OK: accepted); the record states them added to the LCM
     * receiver's. All 0 for a host robot. */
    uint32_t serial_sig[APQ_SIG_VERDICTS];
} robot_lcm_account_t;

/* Open the step and answer buses and name the channels; 0, or -1 after a message. */
int robot_lcm_open(robot_lcm_t *l, const proc_buses_t *buses, const char *prefix, const char *prog);
/* Subscribe to the steps (from here on the step bus keeps what it hears). */
void robot_lcm_listen(robot_lcm_t *l);
void robot_lcm_close(robot_lcm_t *l);

/* Wait up to ms (< 0: until one comes) for one message on the step bus and
 * take it: 0, or -1 when the wait failed (a signal, or LCM). */
int robot_lcm_handle(robot_lcm_t *l, int ms);
/* The next step of the run that passed the checks, 1 (seq and obs set), or
 * 0 when none is waiting or the robot must end (fatal). last_seq: the step
 * answered last (0 before the first): a new step (last_seq + 1) is checked
 * against the ROM before anything is learned from it. */
int robot_lcm_next_step(robot_lcm_t *l, int64_t last_seq, int64_t *seq, apq_obs_t *obs);

/* The hello ("I am up", seq 0) every 0.2 s until the first step; and the
 * refusal of a simulator whose steps do not verify (exit 2, fatal). */
void robot_lcm_hello_if_due(robot_lcm_t *l, double now);
/* After a wait: -1 to go on, or the exit status: 0 once
 * the simulator went quiet for 1 s after the final account, 3 (with a
 * message) after idle_timeout s without a step. */
int robot_lcm_check_end(robot_lcm_t *l, double now, double idle_timeout);
/* A robot that refused the world: hellos with its ROM values, so the
 * simulator learns why it leaves instead of waiting for it to time out. */
void robot_lcm_farewell(robot_lcm_t *l);

void robot_lcm_send_action(robot_lcm_t *l, int64_t seq, uint8_t action);
void robot_lcm_send_report(robot_lcm_t *l, const robot_lcm_account_t *a);

#endif
