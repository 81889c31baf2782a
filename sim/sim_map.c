/* sim_map.c - map text parser with file:line:column errors. */
#include "sim_map.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fnv1a.h"

static int fail(sim_map_error_t *err, int line, int column, const char *fmt, ...)
{
    va_list ap;
    err->line = line;
    err->column = column;
    va_start(ap, fmt);
    vsnprintf(err->message, sizeof err->message, fmt, ap);
    va_end(ap);
    return SIM_MAP_ERR_SYNTAX;
}

static void set_name(sim_map_t *map, const char *file)
{
    const char *base = strrchr(file, '/');
    base = base ? base + 1 : file;
    snprintf(map->name, sizeof map->name, "%s", base);
    char *dot = strrchr(map->name, '.');
    if (dot && strcmp(dot, ".map") == 0) { *dot = '\0'; }
}

int sim_map_parse(const char *text, size_t len, const char *file, sim_map_t *map, sim_map_error_t *err)
{
    memset(map, 0, sizeof *map);
    memset(err, 0, sizeof *err);
    snprintf(err->file, sizeof err->file, "%s", file);
    set_name(map, file);
    map->hash = fnv1a32_bytes(FNV1A32_INIT, text, len);

    /* where each robot's start (k = 0) and goal (k = 1) letter was seen; line 0: not seen */
    int seen_line[APQ_MAX_ROBOTS][2] = {{0}}, seen_col[APQ_MAX_ROBOTS][2] = {{0}};
    int rows = 0, width = 0, grid_ended = 0, grid_ended_line = 0;
    int line = 1;
    size_t i = 0;
    while (i < len) {
        size_t eol = i;
        while (eol < len && text[eol] != '\n') { eol++; }
        size_t n = eol - i;
        if (n > 0 && text[i + n - 1] == '\r') { n--; }
        const char *row = text + i;
        if (n == 0 || row[0] == ';') {
            if (rows > 0 && !grid_ended) { grid_ended = 1; grid_ended_line = line; }
        } else {
            if (grid_ended) {
                return fail(err, line, 1, "grid row after the grid ended at line %d "
                            "(blank or comment lines may not split the grid)", grid_ended_line);
            }
            if (rows == 0) {
                width = (int)n;
                if (width > SIM_MAP_MAX_SIDE) {
                    return fail(err, line, SIM_MAP_MAX_SIDE + 1, "row is %d cells wide; at most %d supported",
                                width, SIM_MAP_MAX_SIDE);
                }
            } else if ((int)n != width) {
                return fail(err, line, (int)(n < (size_t)width ? n + 1 : (size_t)width + 1),
                            "row is %d cells wide, expected %d like line 1 of the grid", (int)n, width);
            }
            if (rows >= SIM_MAP_MAX_SIDE) {
                return fail(err, line, 1, "more than %d rows; at most %d supported", SIM_MAP_MAX_SIDE,
                            SIM_MAP_MAX_SIDE);
            }
            for (int x = 0; x < width; x++) {
                int cell = rows * width + x;
                char c = row[x];
                int robot = -1, is_goal = 0;
                switch (c) {
                case '.': break;
                case '#': map->wall[cell] = 1; break;
                case 'A': case 'B': case 'C': case 'D': robot = c - 'A'; break;
                case 'a': case 'b': case 'c': case 'd': robot = c - 'a'; is_goal = 1; break;
                default:
                    if ((unsigned char)c < 32 || (unsigned char)c > 126) {
                        return fail(err, line, x + 1, "unexpected byte 0x%02x; expected one of . # A-D a-d",
                                    (unsigned)(unsigned char)c);
                    }
                    if ((c >= 'E' && c <= 'Z') || (c >= 'e' && c <= 'z')) {
                        return fail(err, line, x + 1, "unexpected '%c'; expected one of . # A-D a-d "
                                    "(a map has at most %d robots)", c, APQ_MAX_ROBOTS);
                    }
                    return fail(err, line, x + 1, "unexpected '%c'; expected one of . # A-D a-d", c);
                }
                if (robot >= 0) {
                    int *where = &seen_line[robot][is_goal];
                    if (*where) {
                        return fail(err, line, x + 1, "second '%c'; robot %d's %s is already on line %d", c,
                                    robot, is_goal ? "goal" : "start", *where);
                    }
                    *where = line;
                    seen_col[robot][is_goal] = x + 1;
                    if (is_goal) { map->goal[robot] = (uint16_t)cell; }
                    else { map->start[robot] = (uint16_t)cell; }
                }
            }
            rows++;
        }
        i = eol + 1;
        line++;
    }
    if (rows == 0) { return fail(err, 0, 0, "no grid rows found (the map is empty)"); }
    map->width = width;
    map->height = rows;
    if (width * rows < 4) { return fail(err, 0, 0, "grid of %d cells; at least 4 needed", width * rows); }
    _Static_assert(APQ_MAX_ROBOTS == 4, "the map format has the letters A-D and a-d");
    static const char *const what[2] = {"start", "goal"};
    int robots = 0;
    for (int r = 0; r < APQ_MAX_ROBOTS; r++) {
        const int present = seen_line[r][0] || seen_line[r][1];
        const char letter[2] = {(char)('A' + r), (char)('a' + r)};
        if (!present) {
            if (r < 2) { return fail(err, 0, 0, "missing %c (robot %d's start)", letter[0], r); }
            continue;
        }
        if (r > robots) {
            /* the first letter of this robot seen in reading order, so the error points at it */
            int k = !seen_line[r][0] || (seen_line[r][1] && (seen_line[r][1] < seen_line[r][0] ||
                    (seen_line[r][1] == seen_line[r][0] && seen_col[r][1] < seen_col[r][0])));
            return fail(err, seen_line[r][k], seen_col[r][k], "'%c' (robot %d's %s) but no robot %d (%c/%c): "
                        "robots are lettered A, B, C, D without gaps", letter[k], r, what[k], robots,
                        'A' + robots, 'a' + robots);
        }
        for (int k = 0; k < 2; k++) {
            if (!seen_line[r][k]) {
                return fail(err, seen_line[r][!k], seen_col[r][!k], "missing %c (robot %d's %s) for this %c",
                            letter[k], r, what[k], letter[!k]);
            }
        }
        robots = r + 1;
    }
    map->num_robots = robots;
    for (int r = 0; r < map->num_robots; r++) {
        if (sim_map_shortest(map, r) < 0) {
            return fail(err, 0, 0, "robot %d's goal cannot be reached from its start", r);
        }
    }
    return SIM_MAP_OK;
}

int sim_map_load(const char *path, sim_map_t *map, sim_map_error_t *err)
{
    static char text[SIM_MAP_MAX_TEXT + 1];
    memset(err, 0, sizeof *err);
    snprintf(err->file, sizeof err->file, "%s", path);
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(err->message, sizeof err->message, "cannot open: %s", strerror(errno));
        return SIM_MAP_ERR_IO;
    }
    size_t n = fread(text, 1, sizeof text, f);
    int bad = ferror(f);
    fclose(f);
    if (bad) {
        snprintf(err->message, sizeof err->message, "read error");
        return SIM_MAP_ERR_IO;
    }
    if (n > SIM_MAP_MAX_TEXT) {
        snprintf(err->message, sizeof err->message, "file larger than %d bytes", SIM_MAP_MAX_TEXT);
        return SIM_MAP_ERR_SYNTAX;
    }
    return sim_map_parse(text, n, path, map, err);
}

int sim_map_load_or_report(const char *prog, const char *path, sim_map_t *map)
{
    sim_map_error_t err;
    int rc = sim_map_load(path, map, &err);
    if (rc != SIM_MAP_OK) {
        char msg[600];
        sim_map_format_error(&err, msg, sizeof msg);
        fprintf(stderr, "%s: %s\n", prog, msg);
    }
    return rc;
}

void sim_map_format_error(const sim_map_error_t *err, char *buf, size_t size)
{
    if (err->line > 0 && err->column > 0) {
        snprintf(buf, size, "%s:%d:%d: %s", err->file, err->line, err->column, err->message);
    } else if (err->line > 0) {
        snprintf(buf, size, "%s:%d: %s", err->file, err->line, err->message);
    } else {
        snprintf(buf, size, "%s: %s", err->file, err->message);
    }
}

int sim_map_free_cells(const sim_map_t *m)
{
    int n = 0;
    for (int c = 0; c < sim_map_cells(m); c++) { n += !m->wall[c]; }
    return n;
}

int sim_map_neighbour(const sim_map_t *m, int cell, int action)
{
    int x = cell % m->width, y = cell / m->width;
    switch (action) {
    case 0: y--; break; /* N */
    case 1: y++; break; /* S */
    case 2: x--; break; /* W */
    case 3: x++; break; /* E */
    default: return -1;
    }
    if (x < 0 || y < 0 || x >= m->width || y >= m->height) { return -1; }
    return y * m->width + x;
}

int sim_map_shortest(const sim_map_t *m, int robot)
{
    static int16_t dist[SIM_MAP_MAX_CELLS];
    static uint16_t queue[SIM_MAP_MAX_CELLS];
    int cells = sim_map_cells(m);
    for (int c = 0; c < cells; c++) { dist[c] = -1; }
    int head = 0, tail = 0;
    dist[m->start[robot]] = 0;
    queue[tail++] = m->start[robot];
    while (head < tail) {
        int c = queue[head++];
        if (c == m->goal[robot]) { return dist[c]; }
        for (int a = 0; a < 4; a++) {
            int n = sim_map_neighbour(m, c, a);
            if (n >= 0 && !m->wall[n] && dist[n] < 0) {
                dist[n] = (int16_t)(dist[c] + 1);
                queue[tail++] = (uint16_t)n;
            }
        }
    }
    return -1;
}
