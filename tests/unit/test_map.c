/* test_map.c - the map parser: the two maps of the paper, maps of 3 and 4
 * robots, and every syntax error with its line, column and message. */
#define _POSIX_C_SOURCE 200809L
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <cmocka.h>

#include "apq_map_config.h"
#include "fnv1a.h"
#include "sim_map.h"

static sim_map_t map;
static sim_map_error_t err;

static const char *repo_path(const char *rel)
{
    static char buf[1024];
    const char *root = getenv("APQ_REPO");
    snprintf(buf, sizeof buf, "%s/%s", root ? root : ".", rel);
    return buf;
}

static int parse(const char *text)
{
    return sim_map_parse(text, strlen(text), "tests/t.map", &map, &err);
}

/* Parse must fail at line:column with a message containing `needle`, and the
 * formatted error must read "tests/t.map:line:col: message". */
static void expect_error_at(const char *text, int line, int column, const char *needle)
{
    int rc = parse(text);
    if (rc != SIM_MAP_ERR_SYNTAX || err.line != line || err.column != column || !strstr(err.message, needle)) {
        print_error("parse of:\n%s\ngave rc %d at %d:%d '%s'; expected %d:%d with '%s'\n", text, rc, err.line,
                    err.column, err.message, line, column, needle);
        fail();
    }
    char formatted[600], expect[600];
    sim_map_format_error(&err, formatted, sizeof formatted);
    if (line > 0 && column > 0) {
        snprintf(expect, sizeof expect, "tests/t.map:%d:%d: %s", line, column, err.message);
    } else if (line > 0) {
        snprintf(expect, sizeof expect, "tests/t.map:%d: %s", line, err.message);
    } else {
        snprintf(expect, sizeof expect, "tests/t.map: %s", err.message);
    }
    assert_string_equal(formatted, expect);
}

static char *read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    static char buf[SIM_MAP_MAX_TEXT + 1];
    *len = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[*len] = '\0';
    return buf;
}

/* ---- the paper's maps ---------------------------------------------------------- */

static void test_load_5x5(void **state)
{
    const char *path = repo_path("maps/5x5.map");
    assert_int_equal(sim_map_load(path, &map, &err), SIM_MAP_OK);
    assert_int_equal(map.width, 5);
    assert_int_equal(map.height, 5);
    assert_string_equal(map.name, "5x5");
    /* A (1,3), B (3,3), a (3,1), b (1,1) */
    assert_int_equal(map.start[0], 3 * 5 + 1);
    assert_int_equal(map.start[1], 3 * 5 + 3);
    assert_int_equal(map.goal[0], 1 * 5 + 3);
    assert_int_equal(map.goal[1], 1 * 5 + 1);
    /* a two-robot map: the entries of robots 2 and 3 stay 0 */
    assert_int_equal(map.num_robots, 2);
    for (int r = 2; r < APQ_MAX_ROBOTS; r++) {
        assert_int_equal(map.start[r], 0);
        assert_int_equal(map.goal[r], 0);
    }
    assert_int_equal(sim_map_shortest(&map, 0), 4);
    assert_int_equal(sim_map_shortest(&map, 1), 4);
    assert_int_equal(sim_map_cells(&map), 25);
    assert_int_equal(sim_map_free_cells(&map), 25);
    /* the hash is FNV-1a of the file's bytes, the one the 5x5 robot is built with */
    size_t len;
    const char *text = read_file(path, &len);
    assert_int_equal(map.hash, fnv1a32_bytes(FNV1A32_INIT, text, len));
    assert_int_equal(map.hash, APQ_MAP_HASH);
    assert_int_equal(map.width, APQ_MAP_WIDTH);
    assert_int_equal(map.height, APQ_MAP_HEIGHT);
}

static void test_load_23x23(void **state)
{
    assert_int_equal(sim_map_load(repo_path("maps/23x23.map"), &map, &err), SIM_MAP_OK);
    assert_int_equal(map.width, 23);
    assert_int_equal(map.height, 23);
    assert_string_equal(map.name, "23x23");
    /* the same block as 5x5 in the centre: A (10,12), B (12,12), a (12,10), b (10,10) */
    assert_int_equal(map.start[0], 12 * 23 + 10);
    assert_int_equal(map.start[1], 12 * 23 + 12);
    assert_int_equal(map.goal[0], 10 * 23 + 12);
    assert_int_equal(map.goal[1], 10 * 23 + 10);
    assert_int_equal(sim_map_shortest(&map, 0), 4);
    assert_int_equal(sim_map_shortest(&map, 1), 4);
    assert_int_equal(sim_map_free_cells(&map), 529);
    assert_int_not_equal(map.hash, APQ_MAP_HASH);
}

static void test_load_missing_file(void **state)
{
    const char *path = repo_path("maps/does-not-exist.map");
    assert_int_equal(sim_map_load(path, &map, &err), SIM_MAP_ERR_IO);
    assert_string_equal(err.file, path);
    assert_non_null(strstr(err.message, "cannot open"));
    assert_non_null(strstr(err.message, "No such file"));
    char buf[600];
    sim_map_format_error(&err, buf, sizeof buf);
    assert_non_null(strstr(buf, "does-not-exist.map: cannot open"));
    /* a directory cannot be read as a map either */
    assert_int_equal(sim_map_load(repo_path("maps"), &map, &err), SIM_MAP_ERR_IO);
}

static void test_load_too_large(void **state)
{
    char path[] = "/tmp/apq_test_map_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "wb");
    assert_non_null(f);
    for (int i = 0; i < SIM_MAP_MAX_TEXT / 8 + 1; i++) { fputs(";comment", f); }
    fclose(f);
    int rc = sim_map_load(path, &map, &err);
    unlink(path);
    assert_int_equal(rc, SIM_MAP_ERR_SYNTAX);
    assert_non_null(strstr(err.message, "larger than"));
}

/* ---- parsing -------------------------------------------------------------------- */

static void test_parse_walls_name_and_paths(void **state)
{
    const char *text =
        "; a wall row between starts and goals\n"
        "\n"
        ".....\n"
        ".b.a.\n"
        ".###.\n"
        ".A.B.\n"
        ".....\n"
        "\n"
        "; trailing comment\n";
    assert_int_equal(sim_map_parse(text, strlen(text), "some/dir/walls.map", &map, &err), SIM_MAP_OK);
    assert_string_equal(map.name, "walls");
    assert_int_equal(map.width, 5);
    assert_int_equal(map.height, 5);
    /* y counts from the first grid line, not the first file line */
    assert_int_equal(map.start[0], 3 * 5 + 1);
    assert_int_equal(map.goal[1], 1 * 5 + 1);
    assert_int_equal(map.wall[2 * 5 + 1], 1);
    assert_int_equal(map.wall[2 * 5 + 3], 1);
    assert_int_equal(map.wall[2 * 5 + 0], 0);
    assert_int_equal(map.wall[map.start[0]], 0);
    assert_int_equal(sim_map_free_cells(&map), 22);
    /* around the wall row: 6 moves each */
    assert_int_equal(sim_map_shortest(&map, 0), 6);
    assert_int_equal(sim_map_shortest(&map, 1), 6);
    assert_int_equal(map.hash, fnv1a32_bytes(FNV1A32_INIT, text, strlen(text)));
    /* neighbours: N S W E, -1 off the grid */
    assert_int_equal(sim_map_neighbour(&map, 12, 0), 7);
    assert_int_equal(sim_map_neighbour(&map, 12, 1), 17);
    assert_int_equal(sim_map_neighbour(&map, 12, 2), 11);
    assert_int_equal(sim_map_neighbour(&map, 12, 3), 13);
    assert_int_equal(sim_map_neighbour(&map, 0, 0), -1);
    assert_int_equal(sim_map_neighbour(&map, 0, 2), -1);
    assert_int_equal(sim_map_neighbour(&map, 24, 1), -1);
    assert_int_equal(sim_map_neighbour(&map, 24, 3), -1);
    assert_int_equal(sim_map_neighbour(&map, 4, 3), -1); /* no wrap to the next row */
    assert_int_equal(sim_map_neighbour(&map, 5, 2), -1);
    assert_int_equal(sim_map_neighbour(&map, 12, 4), -1);
    /* a name without .map keeps its extension; no directory */
    assert_int_equal(sim_map_parse(text, strlen(text), "grid.txt", &map, &err), SIM_MAP_OK);
    assert_string_equal(map.name, "grid.txt");
}

static void test_parse_no_trailing_newline_and_small(void **state)
{
    assert_int_equal(parse("Ab\naB"), SIM_MAP_OK);
    assert_int_equal(map.width, 2);
    assert_int_equal(map.height, 2);
    assert_int_equal(map.start[0], 0);
    assert_int_equal(map.goal[1], 1);
    assert_int_equal(map.goal[0], 2);
    assert_int_equal(map.start[1], 3);
    assert_int_equal(sim_map_shortest(&map, 0), 1);
    assert_int_equal(parse("AaBb\n"), SIM_MAP_OK);
    assert_int_equal(map.height, 1);
    assert_int_equal(sim_map_shortest(&map, 1), 1);
}

static void test_parse_crlf(void **state)
{
    size_t len;
    const char *lf = read_file(repo_path("maps/5x5.map"), &len);
    static char crlf[2 * SIM_MAP_MAX_TEXT];
    size_t n = 0;
    for (size_t i = 0; i < len; i++) {
        if (lf[i] == '\n') { crlf[n++] = '\r'; }
        crlf[n++] = lf[i];
    }
    static sim_map_t ref;
    assert_int_equal(sim_map_parse(lf, len, "5x5.map", &ref, &err), SIM_MAP_OK);
    assert_int_equal(sim_map_parse(crlf, n, "5x5.map", &map, &err), SIM_MAP_OK);
    assert_int_equal(map.width, 5);
    assert_int_equal(map.height, 5);
    assert_memory_equal(map.wall, ref.wall, sizeof map.wall);
    assert_memory_equal(map.start, ref.start, sizeof map.start);
    assert_memory_equal(map.goal, ref.goal, sizeof map.goal);
    /* line numbers still count CRLF lines: an error on grid line 4 */
    const char *bad = "; crlf\r\n.....\r\n.b.a.\r\n..?..\r\n.A.B.\r\n";
    expect_error_at(bad, 4, 3, "unexpected '?'");
    /* a ragged CRLF row reports the width without the CR */
    expect_error_at("....\r\n.Ab\r\n..aB\r\n", 2, 4, "row is 3 cells wide, expected 4");
}

/* ---- errors --------------------------------------------------------------------- */

static void test_error_unknown_character(void **state)
{
    expect_error_at("; comment\n.....\n.b.a.\n..x..\n.A.B.\n", 4, 3,
                    "unexpected 'x'; expected one of . # A-D a-d (a map has at most 4 robots)");
    expect_error_at(".....\n.b.a.\n..?..\n.A.B.\n", 3, 3, "unexpected '?'; expected one of . # A-D a-d");
    expect_error_at("Z....\n.b.a.\n.....\n.A.B.\n", 1, 1, "unexpected 'Z'");
    /* a space and a tab: non-printables are shown in hex */
    expect_error_at(".....\n.b a.\n.....\n.A.B.\n", 2, 3, "unexpected ' '");
    expect_error_at(".....\n\t.b.a\n.....\n.A.B.\n", 2, 1, "unexpected byte 0x09");
    expect_error_at(".....\n.b.a.\n..\x01..\n.A.B.\n", 3, 3, "unexpected byte 0x01");
    expect_error_at(".....\n.b.a.\n..\xc3\xa9.\n.A.B.\n", 3, 3, "unexpected byte 0xc3");
    /* a stray CR in the middle of a row */
    expect_error_at(".....\n.b\r.a\n.....\n.A.B.\n", 2, 3, "unexpected byte 0x0d");
}

static void test_error_ragged_row(void **state)
{
    /* too short: the column just past its end */
    expect_error_at(".....\n.b.a.\n...\n.A.B.\n", 3, 4, "row is 3 cells wide, expected 5");
    /* too long: the first extra column */
    expect_error_at(".....\n.b.a.\n.......\n.A.B.\n", 3, 6, "row is 7 cells wide, expected 5");
    /* the message names the grid's first line's width */
    expect_error_at("; c\n; c\n...\n.b.a.\n.A.B.\n", 4, 4, "expected 3");
}

static void test_error_missing_markers(void **state)
{
    /* a letter without its partner points at the letter it has */
    expect_error_at(".....\n.b.a.\n.....\n...B.\n", 2, 4, "missing A (robot 0's start) for this a");
    expect_error_at(".....\n.b.a.\n.....\n.A...\n", 2, 2, "missing B (robot 1's start) for this b");
    expect_error_at(".....\n.b...\n.....\n.A.B.\n", 4, 2, "missing a (robot 0's goal) for this A");
    expect_error_at(".....\n...a.\n.....\n.A.B.\n", 4, 4, "missing b (robot 1's goal) for this B");
    /* a robot with neither letter: nowhere to point */
    expect_error_at(".....\n...a.\n.....\n.A...\n", 0, 0, "missing B (robot 1's start)");
    expect_error_at(".....\n.....\n.....\n.....\n", 0, 0, "missing A (robot 0's start)");
    /* robots 2 and 3 too */
    expect_error_at(".....\n.b.a.\n.....\n.A.BC\n", 4, 5, "missing c (robot 2's goal) for this C");
    expect_error_at("..c..\n.b.a.\n.....\n.A.B.\n", 1, 3, "missing C (robot 2's start) for this c");
    expect_error_at("Cc.d.\n.b.a.\n.....\n.A.B.\n", 1, 4, "missing D (robot 3's start) for this d");
    expect_error_at("Cc...\n.b.a.\n.....\n.A.BD\n", 4, 5, "missing d (robot 3's goal) for this D");
}

static void test_error_robot_letters(void **state)
{
    /* D without C: a gap, at the first D/d in reading order */
    expect_error_at(".....\n.b.a.\n..d..\n.A.BD\n", 3, 3,
                    "'d' (robot 3's goal) but no robot 2 (C/c): robots are lettered A, B, C, D without gaps");
    expect_error_at("...D.\n.b.a.\n..d..\n.A.B.\n", 1, 4, "'D' (robot 3's start) but no robot 2");
    expect_error_at("..dD.\n.b.a.\n.....\n.A.B.\n", 1, 3, "'d' (robot 3's goal) but no robot 2");
    /* C and D without B: B is missing first */
    expect_error_at("Cc.Dd\n...a.\n.....\n.A...\n", 0, 0, "missing B (robot 1's start)");
    /* a fifth robot */
    expect_error_at("CcDdE\n.b.a.\n.....\n.A.B.\n", 1, 5, "unexpected 'E'; expected one of . # A-D a-d (a map has at most 4 robots)");
    expect_error_at("CcDde\n.b.a.\n.....\n.A.B.\n", 1, 5, "unexpected 'e'; expected one of . # A-D a-d (a map has at most 4 robots)");
    /* duplicates of the new letters */
    expect_error_at("CcC..\n.b.a.\n.....\n.A.B.\n", 1, 3, "second 'C'; robot 2's start is already on line 1");
    expect_error_at("Cc.Dd\n.b.a.\n.d...\n.A.B.\n", 3, 2, "second 'd'; robot 3's goal is already on line 1");
    /* a goal robot 2 cannot reach */
    expect_error_at("C#c..\n##...\n.b.a.\n.A.B.\n", 0, 0, "robot 2's goal cannot be reached from its start");
}

/* ---- 3 and 4 robots ------------------------------------------------------------- */

static void test_parse_three_and_four_robots(void **state)
{
    const char *three =
        "; three robots\n"
        "c....\n"
        ".b.a.\n"
        "..#..\n"
        ".A.B.\n"
        "....C\n";
    assert_int_equal(parse(three), SIM_MAP_OK);
    assert_int_equal(map.num_robots, 3);
    assert_int_equal(map.start[0], 3 * 5 + 1);
    assert_int_equal(map.start[1], 3 * 5 + 3);
    assert_int_equal(map.start[2], 4 * 5 + 4);
    assert_int_equal(map.goal[0], 1 * 5 + 3);
    assert_int_equal(map.goal[1], 1 * 5 + 1);
    assert_int_equal(map.goal[2], 0);
    assert_int_equal(map.start[3], 0);
    assert_int_equal(map.goal[3], 0);
    assert_int_equal(sim_map_shortest(&map, 2), 8);
    assert_int_equal(sim_map_free_cells(&map), 24);
    assert_int_equal(map.hash, fnv1a32_bytes(FNV1A32_INIT, three, strlen(three)));
    /* letters in any order on the grid; goals may come before starts */
    assert_int_equal(parse("dDcC\nAaBb\n"), SIM_MAP_OK);
    assert_int_equal(map.num_robots, 4);
    assert_int_equal(map.start[3], 1);
    assert_int_equal(map.goal[3], 0);
    assert_int_equal(map.start[2], 3);
    assert_int_equal(map.goal[2], 2);
    assert_int_equal(map.start[0], 4);
    assert_int_equal(map.goal[1], 7);
    for (int r = 0; r < 4; r++) { assert_int_equal(sim_map_shortest(&map, r), 1); }
}

/* Adding robots 2 and 3 to a map leaves robots 0 and 1 where they were, and
 * the two-robot map reads exactly as before (num_robots 2, zeros after). */
static void test_parse_two_robot_maps_unchanged(void **state)
{
    static const char *const names[] = {"5x5", "9x9", "15x15", "23x23", "31x31", "63x63", "5x5_mistime_open",
                                        "5x5_mistime_wall", "coord_bay", "coord_cross", "coord_doorway", "coord_gap"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        char rel[128];
        snprintf(rel, sizeof rel, "maps/%s.map", names[i]);
        assert_int_equal(sim_map_load(repo_path(rel), &map, &err), SIM_MAP_OK);
        assert_int_equal(map.num_robots, 2);
        for (int r = 2; r < APQ_MAX_ROBOTS; r++) {
            assert_int_equal(map.start[r], 0);
            assert_int_equal(map.goal[r], 0);
        }
    }
}

static void test_error_duplicate_markers(void **state)
{
    expect_error_at(".A...\n.b.a.\n.....\n.A.B.\n", 4, 2, "second 'A'; robot 0's start is already on line 1");
    expect_error_at(".....\n.b.a.\n..B..\n.A.B.\n", 4, 4, "second 'B'; robot 1's start is already on line 3");
    expect_error_at(".....\n.baa.\n.....\n.A.B.\n", 2, 4, "second 'a'; robot 0's goal is already on line 2");
    expect_error_at("; x\n....b\n.b.a.\n.....\n.A.B.\n", 3, 2, "second 'b'; robot 1's goal is already on line 2");
}

static void test_error_empty(void **state)
{
    expect_error_at("", 0, 0, "empty");
    expect_error_at("\n\n\n", 0, 0, "empty");
    expect_error_at("; only\n; comments\n", 0, 0, "no grid rows found");
    expect_error_at("\r\n", 0, 0, "empty");
}

static void test_error_grid_split(void **state)
{
    /* a blank line ends the grid at line 3; the row on line 4 is an error */
    expect_error_at(".....\n.b.a.\n\n.A.B.\n", 4, 1, "after the grid ended at line 3");
    /* so does a comment line */
    expect_error_at(".....\n.b.a.\n; note\n.A.B.\n", 4, 1, "after the grid ended at line 3");
    /* and a CRLF blank line */
    expect_error_at(".....\r\n.b.a.\r\n\r\n\r\n.A.B.\r\n", 5, 1, "ended at line 3");
    assert_non_null(strstr(err.message, "may not split the grid"));
}

static void test_error_too_wide_too_tall(void **state)
{
    static char text[8192];
    /* 65 columns on the first row */
    memset(text, '.', 65);
    strcpy(text + 65, "\nAaBb\n");
    expect_error_at(text, 1, 65, "row is 65 cells wide; at most 64 supported");
    /* 64 is fine */
    size_t n = 0;
    memset(text, '.', 64);
    memcpy(text, "AaBb", 4);
    text[64] = '\n';
    text[65] = '\0';
    assert_int_equal(parse(text), SIM_MAP_OK);
    assert_int_equal(map.width, 64);
    /* 65 rows: the 65th row is the error (after two comment lines: line 67) */
    n = (size_t)sprintf(text, "; tall\n; map\nAaBb\n");
    for (int r = 1; r < 65; r++) { n += (size_t)sprintf(text + n, "....\n"); }
    expect_error_at(text, 67, 1, "more than 64 rows");
    /* 64 rows are fine */
    n = (size_t)sprintf(text, "AaBb\n");
    for (int r = 1; r < 64; r++) { n += (size_t)sprintf(text + n, "....\n"); }
    assert_int_equal(parse(text), SIM_MAP_OK);
    assert_int_equal(map.height, 64);
    assert_int_equal(sim_map_cells(&map), 256);
}

static void test_error_unreachable_goal(void **state)
{
    /* a walled in */
    expect_error_at("...#.\n.b#a#\n...#.\n.A.B.\n.....\n", 0, 0, "robot 0's goal cannot be reached from its start");
    /* b walled in */
    expect_error_at(".#...\n#b#a.\n.#...\n.A.B.\n.....\n", 0, 0, "robot 1's goal cannot be reached from its start");
    /* a wall splitting the map */
    expect_error_at(".b.a.\n#####\n.A.B.\n", 0, 0, "robot 0's goal cannot be reached");
    /* a diagonal gap is not a passage */
    expect_error_at("a#...\n#....\n..A..\nb.B..\n", 0, 0, "robot 0's goal cannot be reached");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_load_5x5),
        cmocka_unit_test(test_load_23x23),
        cmocka_unit_test(test_load_missing_file),
        cmocka_unit_test(test_load_too_large),
        cmocka_unit_test(test_parse_walls_name_and_paths),
        cmocka_unit_test(test_parse_no_trailing_newline_and_small),
        cmocka_unit_test(test_parse_crlf),
        cmocka_unit_test(test_error_unknown_character),
        cmocka_unit_test(test_error_ragged_row),
        cmocka_unit_test(test_error_missing_markers),
        cmocka_unit_test(test_error_robot_letters),
        cmocka_unit_test(test_parse_three_and_four_robots),
        cmocka_unit_test(test_parse_two_robot_maps_unchanged),
        cmocka_unit_test(test_error_duplicate_markers),
        cmocka_unit_test(test_error_empty),
        cmocka_unit_test(test_error_grid_split),
        cmocka_unit_test(test_error_too_wide_too_tall),
        cmocka_unit_test(test_error_unreachable_goal),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
