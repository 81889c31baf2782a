/* sim_link.h - the simulator's side of the lockstep protocol, transport-free.
 *
 * The pair of firmware/apq_link.h (the robot's side). The simulator numbers
 * its steps 1, 2, 3, ... and publishes each until every robot has answered
 * it; sim_link decides everything about that and touches no transport:
 *   - which seq to publish (sim_link_begin_step),
 *   - which incoming messages count: the first answer of each robot to the
 *     current seq; everything else is dropped and counted, or ignored,
 *   - when to re-send the step: every resend interval, measured from the
 *     last publication, while a robot has not answered,
 *   - when a robot is silent: nothing that counted from it for longer than
 *     the startup timeout (step 1) or the timeout (every later step),
 *   - how long each robot kept a step waiting at most,
 *   - whether a robot's ROM was built for this world: every action and hello
 *     states the robot's ROM values (action_t.rom_*); one that differs from
 *     the world's (sim_link_params_t.world, what step_t states) ends the run.
 * A SHUTDOWN step is completed by each robot's report (robot_report_t)
 * instead of an action.
 *
 * Clock: every call that needs the time takes `now`, microseconds of any
 * monotonic clock (the process passes its clock, the tests a fake one).
 * The owner calls sim_link_poll at the latest at sim_link_deadline and
 * after each message it handed over, and does what it returns.
 *
 * A message's verdict (SIM_LINK_*, in this order of checks):
 *   undecodable                      the transport says so: dropped_undecodable
 *   other run id, robot id outside
 *   0 .. num_robots - 1              DROP_FOREIGN, dropped_foreign
 *   action or hello whose stated ROM values differ from the world's
 *                                    WRONG_ROM: the link is refused (see
 *                                    sim_link_poll), whatever its seq
 *   action with seq SIM_LINK_SEQ_HELLO
 *                                    HELLO: ignored, not counted, and the
 *                                    robot's silence timer keeps running
 *   seq other than the current step  DROP_STALE, dropped_stale (stale or future)
 *   action outside 0 .. APQ_ACTION_NONE
 *                                    DROP_BAD_ACTION, dropped_bad_action
 *   else                             the robot is heard (its silence timer
 *                                    restarts); an action is ACCEPTED when it
 *                                    is the robot's first to this seq (it
 *                                    answers the step), DUPLICATE after that
 *                                    (the first one stands); a report is
 *                                    ACCEPTED (it completes a SHUTDOWN step). */
#ifndef SIM_LINK_H
#define SIM_LINK_H

#include <stdint.h>
#include <stddef.h>
#include "apq_types.h"

/* The seq of a robot's hello, never a step's (lcmtypes: action_t.SEQ_HELLO). */
#define SIM_LINK_SEQ_HELLO 0

typedef struct {
    int num_robots;             /* the map's, 2 .. APQ_MAX_ROBOTS: the robots every step waits for */
    int64_t run_id;             /* messages of other runs are dropped */
    int64_t resend_us;          /* re-send an unanswered step after this long, > 0 */
    int64_t timeout_us;         /* a robot silent this long ends the run */
    int64_t startup_timeout_us; /* the same for step 1, while the robots start */
    /* The world's gamma, success probability and step reward, Q16.16, as
     * step_t states them: the values the robots' ROMs must have been built
     * for (a 0, here or in a message, is "not stated" and not compared). */
    apq_rom_values_t world;
    /* How a difference is told: the number of values that differ (both
     * stated), each described in `why`. NULL: the one text
     * (firmware/apq_rom_text.h) without a fix; the processes pass the
     * parameter table's proc_rom_mismatch, the same text with the make
     * variable and option that fix it (proc/proc_params.h). */
    int (*rom_mismatch)(const apq_rom_values_t *rom, const apq_rom_values_t *world, char *why, size_t size);
} sim_link_params_t;

enum {
    SIM_LINK_ACCEPTED = 0,      /* the message counts (see above) */
    SIM_LINK_DUPLICATE,         /* a robot's second answer to the seq: ignored */
    SIM_LINK_HELLO,             /* a robot's hello: ignored */
    SIM_LINK_DROP_FOREIGN,
    SIM_LINK_DROP_STALE,
    SIM_LINK_DROP_BAD_ACTION,
    SIM_LINK_WRONG_ROM          /* the robot's ROM was built for another world */
};

/* What sim_link_poll asks the owner to do. */
enum { SIM_LINK_WAIT = 0, SIM_LINK_RESEND, SIM_LINK_SILENT, SIM_LINK_REFUSED };

typedef struct {
    sim_link_params_t params;
    int64_t seq;                /* the step being answered; 0 before the first */
    int shutdown;               /* it is a SHUTDOWN step: reports complete it */
    int64_t sent_us;            /* when it was first published */
    int64_t next_resend_us;     /* sim_link_deadline */
    /* Per robot, entries 0 .. num_robots - 1 (the rest stay 0). */
    uint8_t answered[APQ_MAX_ROBOTS];
    uint8_t reported[APQ_MAX_ROBOTS];
    uint8_t action[APQ_MAX_ROBOTS];          /* the counted answers of this step */
    int64_t last_heard_us[APQ_MAX_ROBOTS];   /* step sent, or last message that counted */
    int64_t longest_wait_us[APQ_MAX_ROBOTS]; /* longest a robot kept one step waiting */
    int silent_robot;           /* after SIM_LINK_SILENT: who, for how long */
    int64_t silent_us;
    int refused_robot;          /* the first robot whose ROM differed, or -1 */
    char refusal[720];          /* why: "robot 0: the ROM was built for ..." */
    int refusal_own;            /* sim_link_refuse's: the refusal says it all (not a ROM's) */
    int64_t resends;
    int64_t dropped_undecodable, dropped_foreign, dropped_stale, dropped_bad_action;
} sim_link_t;

/* params->num_robots must be 2 .. APQ_MAX_ROBOTS (the map's count, checked
 * when the map loaded). */
void sim_link_init(sim_link_t *link, const sim_link_params_t *params);

/* Begin the next step (shutdown != 0: a SHUTDOWN step) at `now`; returns its
 * seq, which the owner publishes now. */
int64_t sim_link_begin_step(sim_link_t *link, int shutdown, int64_t now);

/* Incoming messages; the verdicts are SIM_LINK_ACCEPTED .. WRONG_ROM. */
void sim_link_on_undecodable(sim_link_t *link);
/* rom: the ROM values the action or hello states (NULL: none stated). */
int sim_link_on_action(sim_link_t *link, int64_t run_id, int64_t seq, int robot_id, int action,
                       const apq_rom_values_t *rom, int64_t now);
int sim_link_on_report(sim_link_t *link, int64_t run_id, int64_t seq, int robot_id, int64_t now);

/* Refuse robot `robot_id` for a reason of the owner's (its messages cannot
 * be verified, proc/proc_key.h): as a ROM mismatch ends the run (exit 2),
 * refusal = "robot <id>: <why>". Only the first refusal stands. */
void sim_link_refuse(sim_link_t *link, int robot_id, const char *why);

/* Every robot has answered the current step (reported, for a SHUTDOWN step);
 * never once the link is refused. */
int sim_link_step_done(const sim_link_t *link);
/* The counted answers of the current step, one per robot, once it is done. */
const uint8_t *sim_link_actions(const sim_link_t *link);

/* When the owner must call sim_link_poll at the latest (the next re-send). */
int64_t sim_link_deadline(const sim_link_t *link);
/* Account the time up to `now` for the robots still waiting and decide:
 * SIM_LINK_REFUSED once a robot's ROM differed from the world (refused_robot
 * and refusal say which and why, with both values; the run should end, exit
 * 2), else SIM_LINK_SILENT when one has been silent for longer than the timeout
 * (silent_robot, the highest such id, and silent_us say which and how long;
 * the run should end), else SIM_LINK_RESEND when the deadline has come (the
 * owner publishes the step again; the next deadline counts from `now`),
 * else SIM_LINK_WAIT. */
int sim_link_poll(sim_link_t *link, int64_t now);

/* An owner with its own re-send timer (sim_session's adaptive one): the
 * deadline becomes `at`, until the next sim_link_begin_step or RESEND
 * (which set it from resend_us again; the owner sets its own after them). */
void sim_link_set_deadline(sim_link_t *link, int64_t at);

#endif
