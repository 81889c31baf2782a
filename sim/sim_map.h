/* sim_map.h - grid maps: parsing the text format, BFS distances.
 *
 * Format (one cell a character, one row a line, all rows equally wide):
 *   .  free cell          #  wall
 *   A  robot 0's start    a  robot 0's goal
 *   B  robot 1's start    b  robot 1's goal
 *   C  robot 2's start    c  robot 2's goal   (optional)
 *   D  robot 3's start    d  robot 3's goal   (optional, only with C)
 * A map has 2 to APQ_MAX_ROBOTS (4) robots, lettered without gaps (A B,
 * A B C or A B C D), each start exactly once and with its goal; the number
 * of robots is the map's num_robots. Two-robot maps read as they always did.
 * Lines whose first character is ';' are comments and so are empty lines
 * before and after the grid. The top line is the north edge. Cell index is
 * y * width + x with y counted from the top. */
#ifndef SIM_MAP_H
#define SIM_MAP_H

#include <stddef.h>
#include <stdint.h>
#include "apq_types.h"

#define SIM_MAP_MAX_SIDE 64
#define SIM_MAP_MAX_CELLS (SIM_MAP_MAX_SIDE * SIM_MAP_MAX_SIDE)
#define SIM_MAP_MAX_TEXT (64 * 1024)

typedef struct {
    int width;
    int height;
    int num_robots;           /* 2..APQ_MAX_ROBOTS: robots 0..num_robots-1 */
    uint8_t wall[SIM_MAP_MAX_CELLS];
    uint16_t start[APQ_MAX_ROBOTS]; /* entries from num_robots on are 0 */
    uint16_t goal[APQ_MAX_ROBOTS];
    uint32_t hash;            /* FNV-1a 32 of the file's bytes (fnv1a.h) */
    char name[64];            /* file name without directory and .map */
} sim_map_t;

typedef struct {
    char file[256];
    int line;                 /* 1-based, 0 when not about a line */
    int column;               /* 1-based, 0 when not about a column */
    char message[200];
} sim_map_error_t;

enum { SIM_MAP_OK = 0, SIM_MAP_ERR_IO = -1, SIM_MAP_ERR_SYNTAX = -2 };

/* Parse map text; `file` names it in errors and gives the map its name. */
int sim_map_parse(const char *text, size_t len, const char *file, sim_map_t *map, sim_map_error_t *err);
/* Read and parse a file. */
int sim_map_load(const char *path, sim_map_t *map, sim_map_error_t *err);
/* sim_map_load for a process main: on failure prints "prog: file:line:col:
 * message" to stderr. Returns the sim_map_load result. */
int sim_map_load_or_report(const char *prog, const char *path, sim_map_t *map);
/* "file:line:col: message" into buf. */
void sim_map_format_error(const sim_map_error_t *err, char *buf, size_t size);

static inline int sim_map_cells(const sim_map_t *m) { return m->width * m->height; }
int sim_map_free_cells(const sim_map_t *m);
/* Neighbour of `cell` in direction `action` (N,S,W,E), or -1 off the grid. */
int sim_map_neighbour(const sim_map_t *m, int cell, int action);
/* Shortest number of moves from robot's start to its goal; -1 if unreachable. */
int sim_map_shortest(const sim_map_t *m, int robot);

#endif
