/* apq_romgen.c - build-time generator of a map's robot configuration and ROM.
 *
 * Writes <out>/apq_map_config.h (the sizes and constants the firmware is
 * compiled with, the map's robot count among them) and <out>/apq_rom.c
 * (equation 7's single-agent Q values of every robot of the map as a const
 * Q16.16 table). One firmware build per map.
 *
 * The build asks it first about every map (--info: the sizes, and whether
 * the robot's dense agent fits the host RAM budget), and it refuses to write
 * a map whose agent is over --max-agent-bytes, before anything is compiled. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "apq_types.h"
#include "heur.h"
#include "proc_params.h"
#include "proc_util.h"
#include "sim_joint.h"
#include "sim_map.h"
#include "sim_world.h"

static heur_solution_t solution[APQ_MAX_ROBOTS];

static void usage(FILE *f, const char *prog)
{
    fprintf(f,
            "usage: %s --map FILE --out DIR [options]\n"
            "       %s --map FILE --info [--max-agent-bytes N]\n"
            "Solve the single-agent MDP of each robot on FILE by value iteration and\n"
            "write DIR/apq_map_config.h and DIR/apq_rom.c for the firmware build.\n",
            prog, prog);
    proc_params_help(f, &(proc_cli_t){.scope = PROC_ROMGEN});
}

/* A byte count: decimal digits, optionally K, M or G (powers of 1024). */
static int parse_bytes(const char *s, uint64_t *out)
{
    char *end;
    if (*s < '0' || *s > '9') { return 0; }
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    int shift = 0;
    if (*end == 'K') { shift = 10; end++; }
    else if (*end == 'M') { shift = 20; end++; }
    else if (*end == 'G') { shift = 30; end++; }
    if (errno != 0 || *end != '\0' || v > (UINT64_MAX >> shift)) { return 0; }
    *out = (uint64_t)v << shift;
    return 1;
}

/* n with thousands separators, for messages. */
static const char *with_commas(uint64_t n, char buf[32])
{
    char digits[24];
    int len = snprintf(digits, sizeof digits, "%llu", (unsigned long long)n), o = 0;
    for (int i = 0; i < len; i++) {
        if (i > 0 && (len - i) % 3 == 0) { buf[o++] = ','; }
        buf[o++] = digits[i];
    }
    buf[o] = '\0';
    return buf;
}

/* What one run of apq_romgen was asked for. */
typedef struct {
    proc_values_t values;      /* the parameter table's, for the world and the defaults */
    const char *map_path;
    const char *out_dir;       /* NULL with --info */
    double gamma;
    int info;                  /* --info: only describe the map */
    uint64_t max_agent_bytes;  /* UINT64_MAX: no budget */
} romgen_opts_t;

/* -1 to go on, else the exit code (after --help or a message). */
static int romgen_parse_options(int argc, char **argv, romgen_opts_t *o)
{
    const proc_cli_t cli = {.scope = PROC_ROMGEN, .prog = "apq_romgen", .usage = usage};
    proc_values_t *v = &o->values;
    int prc = proc_params_parse(&cli, argc, argv, v);
    if (prc != PROC_PARSE_OK) { return prc == PROC_PARSE_HELP ? 0 : 2; }
    o->map_path = v->v[PP_MAP_FILE].text;
    o->out_dir = v->v[PP_OUT_ROMGEN].given ? v->v[PP_OUT_ROMGEN].text : NULL;
    o->gamma = v->v[PP_GAMMA].real;
    o->info = v->v[PP_INFO].flag;
    o->max_agent_bytes = UINT64_MAX;
    if (v->v[PP_MAX_AGENT_BYTES].given && !parse_bytes(v->v[PP_MAX_AGENT_BYTES].text, &o->max_agent_bytes)) {
        fprintf(stderr, "apq_romgen: --max-agent-bytes expects a byte count like 1073741824 or 1G, got '%s'\n",
                v->v[PP_MAX_AGENT_BYTES].text);
        return 2;
    }
    if (!o->out_dir && !o->info) {
        fprintf(stderr, "apq_romgen: --out DIR is required (or --info)\n");
        return 2;
    }
    return -1;
}

/* --info's line, or the refusal of a map whose robot would not fit: -1 to
 * go on and write the map, else the exit code. The dense agent of the
 * 32-bit build is measured (the 16-bit one is smaller). */
static int romgen_size_check(const romgen_opts_t *o, const sim_map_t *map)
{
    const uint64_t cells = (uint64_t)sim_map_cells(map);
    /* Two robots: the pair learner's dense agent. More: the N-robot
     * learner's value store of the default capacities (firmware/apq_multi.h:
     * 2048 states of an 8-byte key, a history of 4 or 8 bytes and its length;
     * 4096 values of a 4-byte key and a 32-bit value), whatever the map. */
    const uint64_t agent_bytes = map->num_robots == 2 ? APQ_AGENT_BYTES(cells * cells, 4)
                               : 2048u * (8u + (map->num_robots == 3 ? 4u : 8u) + 1u) + 4096u * 8u + 128u;
    const int fits = agent_bytes <= o->max_agent_bytes;
    if (o->info) {
        printf("name=%s width=%d height=%d cells=%llu robots=%d agent_bytes=%llu", map->name, map->width,
               map->height, (unsigned long long)cells, map->num_robots, (unsigned long long)agent_bytes);
        if (o->max_agent_bytes != UINT64_MAX) { printf(" fits=%s", fits ? "yes" : "no"); }
        printf("\n");
        return 0;
    }
    if (!fits) {
        char need[32], have[32];
        fprintf(stderr,
                "apq_romgen: %s: the robot's dense agent for this %dx%d map (%llu joint states) needs %s bytes"
                " (%.1f MiB), over the host RAM budget of %s bytes (%.1f MiB, --max-agent-bytes)\n",
                o->map_path, map->width, map->height, (unsigned long long)(cells * cells),
                with_commas(agent_bytes, need), (double)agent_bytes / 1048576.0,
                with_commas(o->max_agent_bytes, have), (double)o->max_agent_bytes / 1048576.0);
        return 2;
    }
    return -1;
}

/* The world, its joint plan and each robot's single-agent values into
 * `solution`: 0, else the exit code after a message. The first build step
 * of a map's robot: nothing is written for a map on which no evaluation
 * could ever be solved. */
static int romgen_solve(const romgen_opts_t *o, const sim_map_t *map, const sim_world_params_t *wp,
                        sim_world_t *world)
{
    char why[200];
    if (sim_world_init(world, map, wp, why, sizeof why) != 0) {
        fprintf(stderr, "apq_romgen: %s\n", why);
        return 2;
    }
    /* The first build step of a map's robot: nothing is written for a map
     * on which no evaluation could ever be solved. */
    static sim_joint_t joint; /* only whether a plan exists: the ROM holds no optimum */
    if (map->num_robots == 2) {
        if (sim_joint_solve_required("apq_romgen", o->map_path, world, &joint) != 0) { return 2; }
    } else {
        /* More robots: every robot must reach its goal alone (the N-robot
         * joint search is the run's, sim_joint_solve, bounded). */
        for (int r = 0; r < map->num_robots; r++) {
            if (world->shortest[r] < 0) {
                fprintf(stderr, "apq_romgen: %s: robot %d (%c) cannot reach its goal %c even alone; refused\n",
                        o->map_path, r, 'A' + r, 'a' + r);
                return 2;
            }
        }
    }
    for (int r = 0; r < map->num_robots; r++) {
        if (heur_solve(world, r, o->gamma, &solution[r]) != 0) {
            fprintf(stderr, "apq_romgen: value iteration for robot %d did not converge\n", r);
            return 1;
        }
    }
    return 0;
}

/* out_dir/name opened for writing, or NULL after a message. */
static FILE *romgen_create(const romgen_opts_t *o, const char *name, char *path, size_t size)
{
    snprintf(path, size, "%s/%s", o->out_dir, name);
    FILE *f = fopen(path, "w");
    if (!f) { fprintf(stderr, "apq_romgen: --out %s: cannot write %s: %s\n", o->out_dir, path, strerror(errno)); }
    return f;
}

/* 0 when `f` (at `path`) was written and closed, else 1 after a message. */
static int romgen_close(FILE *f, const char *path)
{
    if (fclose(f) != 0) { fprintf(stderr, "apq_romgen: write error on %s\n", path); return 1; }
    return 0;
}

/* out_dir/apq_map_config.h: the sizes and constants the firmware is compiled with. */
static int romgen_write_config(const romgen_opts_t *o, const sim_map_t *map, const sim_world_params_t *wp,
                               const sim_world_t *world)
{
    const proc_values_t *v = &o->values;
    char path[1024];
    FILE *f = romgen_create(o, "apq_map_config.h", path, sizeof path);
    if (!f) { return 2; } /* an unwritable --out */
    fprintf(f, "/* Generated by apq_romgen from %s; do not edit. */\n"
               "#ifndef APQ_MAP_CONFIG_H\n#define APQ_MAP_CONFIG_H\n"
               "#define APQ_MAP_NAME \"%s\"\n#define APQ_MAP_HASH 0x%08xu\n"
               "#define APQ_MAP_WIDTH %d\n#define APQ_MAP_HEIGHT %d\n"
               "/* The map's robots: the learner's player count (apq_types.h's\n"
               " * fallback of 2 is replaced). */\n"
               "#undef APQ_NUM_ROBOTS\n#define APQ_NUM_ROBOTS %d\n"
               "/* discount factor %.6g and move success probability %.6g, Q16.16 */\n"
               "#define APQ_GAMMA_Q16 %d\n#define APQ_SUCCESS_Q16 %d\n"
               "#define APQ_REWARD_STEP_Q16 %d\n"
               "/* The default learning parameters of the parameter table\n"
               " * (proc/proc_params.c), for an image with no host to set them. */\n"
               "#define APQ_DEFAULT_ALPHA0_Q16 %d\n#define APQ_DEFAULT_ALPHA_DECAY %u\n"
               "#define APQ_DEFAULT_EPSILON0_Q16 %d\n#define APQ_DEFAULT_EPSILON_DECAY %u\n"
               "#define APQ_DEFAULT_SAMPLE %u\n#define APQ_DEFAULT_SEED %llu\n"
               "#endif\n",
            o->map_path, map->name, (unsigned)map->hash, map->width, map->height, map->num_robots, o->gamma,
            wp->success_prob,
            (int)q16_from_double(o->gamma), (int)world->success_q16, (int)world->reward_step_q16,
            (int)q16_from_double(v->v[PP_ALPHA0].real), (unsigned)v->v[PP_ALPHA_DECAY].i64,
            (int)q16_from_double(v->v[PP_EPSILON0].real), (unsigned)v->v[PP_EPSILON_DECAY].i64,
            (unsigned)v->v[PP_SAMPLE].i64, (unsigned long long)v->v[PP_SEED].u64);
    return romgen_close(f, path);
}

/* out_dir/apq_rom.c: equation 7's single-agent Q values of every robot (`solution`). */
static int romgen_write_rom(const romgen_opts_t *o, const sim_map_t *map, const sim_world_t *world)
{
    char path[1024];
    FILE *f = romgen_create(o, "apq_rom.c", path, sizeof path);
    if (!f) { return 2; } /* an unwritable --out */
    fprintf(f, "/* Generated by apq_romgen from %s; do not edit.\n"
               " * Recipe: value iteration on one robot alone on the map (move succeeds\n"
               " * with p = %d/65536, else stays; walls block; reward %d/65536 off the goal,\n"
               " * 0 at the goal; gamma = %d/65536) until max |dU| < 1e-13, then\n"
               " * Q(c, a) = r + gamma * (p U(next) + (1 - p) U(c)) rounded to Q16.16\n"
               " * (nearest, ties away from zero). Wall cells hold 0. */\n"
               "#include \"apq.h\"\n\n#ifndef APQ_ROM_ATTR\n#define APQ_ROM_ATTR\n#endif\n\n"
               "const q16_16_t apq_rom_single_q[APQ_NUM_ROBOTS][APQ_NUM_CELLS][APQ_NUM_ACTIONS] APQ_ROM_ATTR = {\n",
            o->map_path, (int)world->success_q16, (int)world->reward_step_q16, (int)q16_from_double(o->gamma));
    for (int r = 0; r < map->num_robots; r++) {
        fprintf(f, "  { /* robot %d: %d sweeps, residual %.3g */\n", r, solution[r].iterations, solution[r].residual);
        for (int cell = 0; cell < sim_map_cells(map); cell++) {
            if (cell % map->width == 0) { fprintf(f, "    /* y = %d */\n", cell / map->width); }
            fprintf(f, "    {");
            for (int a = 0; a < 4; a++) {
                fprintf(f, "%s%d", a ? ", " : "", (int)q16_from_double(solution[r].q[cell][a]));
            }
            fprintf(f, "},\n");
        }
        fprintf(f, "  },\n");
    }
    fprintf(f, "};\n");
    return romgen_close(f, path);
}

int main(int argc, char **argv)
{
    static romgen_opts_t o;
    int rc = romgen_parse_options(argc, argv, &o);
    if (rc >= 0) { return rc; }
    sim_world_params_t wp;
    proc_params_to_world(&o.values, &wp);
    static sim_map_t map;
    if (sim_map_load_or_report("apq_romgen", o.map_path, &map) != SIM_MAP_OK) { return 2; }
    if ((rc = romgen_size_check(&o, &map)) >= 0) { return rc; }
    static sim_world_t world;
    char probe[1100]; /* an unwritable --out is refused before the solve, which may take long */
    snprintf(probe, sizeof probe, "%s/apq_map_config.h", o.out_dir);
    if (!proc_check_writable("apq_romgen", "out", probe)) { return 2; }
    if ((rc = romgen_solve(&o, &map, &wp, &world)) != 0) { return rc; }
    if ((rc = romgen_write_config(&o, &map, &wp, &world)) != 0) { return rc; }
    return romgen_write_rom(&o, &map, &world);
}
