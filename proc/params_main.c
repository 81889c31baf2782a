/* params_main.c - build/bin/apq_params: the parameter table for the tools
 * that are not C.
 *
 *   apq_params --json build/apq_params.json --mk build/apq_params.mk
 *
 * The JSON is what the Python tools read (host_tools/apq_tools/params.py);
 * the makefile holds the Makefile's defaults (VAR ?= value), the help text of
 * each make variable, and the option lists of sim-run and apq_romgen in
 * terms of the make variables. Both are written to a temporary file and
 * renamed, so a reader never sees half of one. */
#define _POSIX_C_SOURCE 200809L
#include <inttypes.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "proc_params.h"

static const char *kind_name(proc_kind_t k)
{
    switch (k) {
    case PROC_REAL: return "real";
    case PROC_INT: return "int";
    case PROC_U64: return "u64";
    case PROC_TEXT: return "text";
    case PROC_CHOICE: return "choice";
    case PROC_FLAG: return "flag";
    case PROC_SEEDS: return "seeds";
    }
    return "?";
}

static void json_string(FILE *f, const char *s)
{
    if (!s) {
        fputs("null", f);
        return;
    }
    fputc('"', f);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') { fprintf(f, "\\%c", c); }
        else if (c == '\n') { fputs("\\n", f); }
        else if (c < 0x20) { fprintf(f, "\\u%04x", c); }
        else { fputc(c, f); }
    }
    fputc('"', f);
}

static void json_real(FILE *f, double v)
{
    char buf[40];
    proc_params_real_text(v, buf, sizeof buf);
    fputs(buf, f);
}

static void write_json(FILE *f)
{
    fprintf(f, "{\n  \"generated_by\": \"build/bin/apq_params from proc/proc_params.c\",\n"
               "  \"scopes\": [");
    for (int b = 0; b < PROC_NUM_SCOPES; b++) {
        fprintf(f, "%s", b ? ", " : "");
        json_string(f, proc_scope_name(1u << b));
    }
    fprintf(f, "],\n  \"params\": [\n");
    for (int i = 0; i < PP_COUNT; i++) {
        const proc_param_t *p = &proc_params_table[i];
        fprintf(f, "    {\"id\": \"%s\", \"name\": ", proc_param_ids[i]);
        json_string(f, p->name);
        fprintf(f, ", \"type\": \"%s\", \"min\": ", kind_name(p->kind));
        if (p->kind == PROC_REAL) { json_real(f, p->lo); }
        else if (p->kind == PROC_INT) { fprintf(f, "%" PRId64, p->ilo); }
        else if (p->kind == PROC_U64 || p->kind == PROC_SEEDS) { fputs("0", f); }
        else { fputs("null", f); }
        fputs(", \"max\": ", f);
        if (p->kind == PROC_REAL) { json_real(f, p->hi); }
        else if (p->kind == PROC_INT) { fprintf(f, "%" PRId64, p->ihi); }
        else if (p->kind == PROC_U64 || p->kind == PROC_SEEDS) { fprintf(f, "%" PRIu64, UINT64_MAX); }
        else { fputs("null", f); }
        fputs(", \"default\": ", f);
        if (p->flags & (PROC_F_REQUIRED | PROC_F_UNSET)) { fputs("null", f); }
        else if (p->kind == PROC_REAL) { json_real(f, p->def); }
        else if (p->kind == PROC_INT) { fprintf(f, "%" PRId64, p->idef); }
        else if (p->kind == PROC_U64 || p->kind == PROC_SEEDS) { fprintf(f, "%" PRIu64, p->udef); }
        else if (p->kind == PROC_FLAG) { fputs("false", f); }
        else { json_string(f, p->sdef); }
        fputs(", \"choices\": ", f);
        if (p->kind == PROC_CHOICE) {
            fputc('[', f);
            const char *s = p->choices;
            for (int k = 0; *s; k++) {
                size_t len = strcspn(s, "|");
                fprintf(f, "%s\"%.*s\"", k ? ", " : "", (int)len, s);
                s += len;
                if (*s == '|') { s++; }
            }
            fputc(']', f);
        } else {
            fputs("null", f);
        }
        fprintf(f, ", \"max_len\": ");
        if (p->kind == PROC_TEXT && p->max_len) { fprintf(f, "%zu", p->max_len); }
        else { fputs("null", f); }
        fputs(", \"metavar\": ", f);
        json_string(f, p->metavar);
        fprintf(f, ", \"rom\": %s, \"required\": %s, \"process\": %s, \"unset\": ",
                p->flags & PROC_F_ROM ? "true" : "false", p->flags & PROC_F_REQUIRED ? "true" : "false",
                p->flags & PROC_F_PROCESS ? "true" : "false");
        json_string(f, p->flags & PROC_F_UNSET ? p->unset_help : NULL);
        fputs(", \"scopes\": [", f);
        int first = 1;
        for (int b = 0; b < PROC_NUM_SCOPES; b++) {
            if (!(p->scopes & (1u << b))) { continue; }
            fprintf(f, "%s", first ? "" : ", ");
            json_string(f, proc_scope_name(1u << b));
            first = 0;
        }
        fputs("], \"make_var\": ", f);
        json_string(f, p->make_var);
        fputs(", \"summary_key\": ", f);
        json_string(f, p->summary_key);
        fputs(", \"help\": ", f);
        json_string(f, p->help);
        fprintf(f, "}%s\n", i + 1 < PP_COUNT ? "," : "");
    }
    fprintf(f, "  ]\n}\n");
}

/* A make variable's value that make and a single-quoted shell word both
 * take literally: '#' and '$' escaped for make, ' closed and reopened. */
static void mk_text(FILE *f, const char *s)
{
    for (; *s; s++) {
        if (*s == '#') { fputs("\\#", f); }
        else if (*s == '$') { fputs("$$", f); }
        else if (*s == '\'') { fputs("'\\''", f); }
        else if (*s == '\n') { fputc(' ', f); }
        else { fputc(*s, f); }
    }
}

static void mk_args(FILE *f, const char *var, unsigned scope, unsigned need_flags)
{
    fprintf(f, "%s =", var);
    for (int i = 0; i < PP_COUNT; i++) {
        const proc_param_t *p = &proc_params_table[i];
        if ((p->scopes & scope) && p->make_var && (p->flags & need_flags) == need_flags) {
            fprintf(f, " --%s $(%s)", p->name, p->make_var);
        }
    }
    fputc('\n', f);
}

static void write_mk(FILE *f)
{
    fprintf(f, "# build/apq_params.mk - generated by build/bin/apq_params from the parameter table\n"
               "# (proc/proc_params.c); do not edit. Included by the Makefile.\n\n"
               "# The run options of make sim-run (make VAR=value), and those built into the ROM.\n"
               "APQ_PARAM_VARS :=");
    for (int i = 0; i < PP_COUNT; i++) {
        if (proc_params_table[i].make_var) { fprintf(f, " %s", proc_params_table[i].make_var); }
    }
    fprintf(f, "\nAPQ_ROM_VARS :=");
    for (int i = 0; i < PP_COUNT; i++) {
        const proc_param_t *p = &proc_params_table[i];
        if (p->make_var && (p->flags & PROC_F_ROM)) { fprintf(f, " %s", p->make_var); }
    }
    fprintf(f, "\n\n# Defaults (the command line or the environment may set them).\n");
    for (int i = 0; i < PP_COUNT; i++) {
        const proc_param_t *p = &proc_params_table[i];
        if (!p->make_var) { continue; }
        char def[128];
        proc_params_default_text(p, def, sizeof def);
        fprintf(f, "%s ?= ", p->make_var);
        mk_text(f, def);
        fputc('\n', f);
    }
    fprintf(f, "\n# make help: what each variable means.\n");
    for (int i = 0; i < PP_COUNT; i++) {
        const proc_param_t *p = &proc_params_table[i];
        if (!p->make_var) { continue; }
        fprintf(f, "APQ_HELP.%s := --%s: ", p->make_var, p->name);
        mk_text(f, p->help);
        if (p->flags & PROC_F_ROM) { fputs(" (built into the ROM)", f); }
        fputc('\n', f);
    }
    fprintf(f, "\n# The options of sim-run and of apq_romgen's ROM, from the variables above.\n");
    mk_args(f, "APQ_RUN_ARGS", PROC_SIMRUN, 0);
    mk_args(f, "APQ_ROM_ARGS", PROC_ROMGEN, PROC_F_ROM);
}

/* 0, or the exit status after a message: 2 when FILE cannot be created (a bad option), 1 when writing it fails. */
static int write_file(const char *prog, const char *opt, const char *path, void (*writer)(FILE *))
{
    char tmp[1100];
    snprintf(tmp, sizeof tmp, "%s.tmp", path);
    FILE *f = fopen(tmp, "w");
    if (!f) {
        fprintf(stderr, "%s: %s %s: cannot write %s: %s\n", prog, opt, path, tmp, strerror(errno));
        return 2;
    }
    writer(f);
    if (fclose(f) != 0 || rename(tmp, path) != 0) {
        fprintf(stderr, "%s: %s %s: %s\n", prog, opt, path, strerror(errno));
        return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    const char *json = NULL, *mk = NULL;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--json") == 0 && i + 1 < argc) { json = argv[++i]; }
        else if (strcmp(argv[i], "--mk") == 0 && i + 1 < argc) { mk = argv[++i]; }
        else if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            printf("usage: %s [--json FILE] [--mk FILE]\n"
                   "Write the parameter table (proc/proc_params.c) as JSON for the Python tools\n"
                   "and as a makefile of defaults for the Makefile.\n", argv[0]);
            return 0;
        } else {
            fprintf(stderr, "%s: unexpected argument '%s'; try --help\n", argv[0], argv[i]);
            return 2;
        }
    }
    if (!json && !mk) {
        fprintf(stderr, "%s: nothing to write: give --json FILE and/or --mk FILE\n", argv[0]);
        return 2;
    }
    int rc = json ? write_file(argv[0], "--json", json, write_json) : 0;
    if (!rc && mk) { rc = write_file(argv[0], "--mk", mk, write_mk); }
    return rc;
}
