/* bridge_main.c - a robot on a serial line, as a robot process of the LCM run.
 *
 * Joins the run as robot N exactly as firmware/host/robot_main.c does (the
 * hello, the answers on <prefix>ACTION and the final account on <prefix>ROBOT
 * on the answer bus, the steps heard on the step bus (proc_util.h), the same
 * run id and seq), but the robot is the Cortex-M4 image
 * (build/arm/<map>/apq_robot_uart.elf) behind a UART: by default under
 * qemu-system-arm, which the bridge starts, connects to through a unix
 * socket chardev and ends with the run; with --device, a real board on a
 * USB serial adapter. Messages cross the line as COBS frames with a CRC-16
 * (firmware/apq_frame.h, apq_wire.h). The learning happens in the image:
 * the bridge holds no agent, only the step in flight.
 *
 * Serial flow: the bridge sends the image a CONFIG (the run's parameters)
 * until it answers with an ACK; then it forwards each STEP and keeps at
 * most one in flight. A STEP whose answer is lost on the line is sent
 * again after --serial-resend-ms; the simulator's own re-sends of the step
 * in flight are absorbed, and a re-send of a step already answered goes to
 * the image, which answers it again from its apq_link cache. With the
 * --wire-* options the bridge drops, corrupts and inserts bytes on the line,
 * each direction from its own seeded stream. */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "apq_action_t.h"
#include "apq_frame.h"
#include "apq_robot_report_t.h"
#include "apq_step_t.h"
#include "apq_wire.h"
#include "proc_fault.h"
#include "proc_params.h"
#include "proc_util.h"
#include "rng.h"

/* Seeded damage of the byte stream in one direction. */
typedef struct {
    rng_t rng;
    int32_t drop_q16, corrupt_q16, noise_q16;
    uint64_t dropped, corrupted, inserted;
} wire_fault_t;

typedef struct {
    const char *prog;
    lcm_t *lcm[PROC_NUM_BUSES]; /* the step bus (subscribed) and the answer bus (publish only) */
    int64_t run_id;
    apq_wire_config_t config;
    apq_wire_ack_t ack;
    char ch_action[96], ch_robot[96];
    proc_fault_t fault_tx, fault_rx;
    wire_fault_t wire_tx, wire_rx;
    /* the line */
    int fd;
    apq_frame_dec_t dec;
    uint64_t bad_type, bad_len, frames_sent;
    /* QEMU */
    pid_t qemu_pid;
    int qemu_err_fd;
    char qemu_line[512];
    size_t qemu_line_len;
    int qemu_status;
    /* the step in flight */
    int64_t inflight_seq;
    uint8_t inflight_frame[APQ_FRAME_MAX_WIRE];
    size_t inflight_len;
    double inflight_sent, resend_s;
    uint64_t serial_resends, sim_resends_absorbed;
    /* LCM side, as robot_main.c */
    uint64_t dropped_undecodable, dropped_foreign;
    apq_wire_report_t report;
    int have_report;
    int ack_state; /* 0 waiting for the image's ACK, 1 accepted, 2 refused */
    int got_step, shutdown_seen, fatal, quiet;
    double last_message;
} bridge_t;

static void usage(FILE *f, const char *prog)
{
    fprintf(f,
            "usage: %s --id 0|1 --image ELF [options]\n"
            "       %s --id 0|1 --device TTY [options]\n"
            "One robot of the LCM run, played by the Cortex-M4 robot image on a serial line: under\n"
            "qemu-system-arm (started and ended by the bridge) or on a board (--device). It takes\n"
            "the options of build/maps/<map>/apq_robot (the image checks --sample against its p;\n"
            "the run seed goes to the image, which derives the robot's stream from it), then the\n"
            "serial line's.\n",
            prog, prog);
    proc_params_help(f, &(proc_cli_t){.scope = PROC_BRIDGE});
    fprintf(f, "Exit status: 0 the run ended, 1 QEMU or the line failed, 2 bad options, a missing image\n"
               "or QEMU, or a robot image that refuses the run; 3 no step for --idle-timeout.\n");
}

/* ---- the line ---------------------------------------------------------------- */

static void wire_fault_init(wire_fault_t *f, double drop, double corrupt, double noise, uint64_t seed)
{
    rng_seed(&f->rng, seed);
    f->drop_q16 = (int32_t)lround(drop * 65536.0);
    f->corrupt_q16 = (int32_t)lround(corrupt * 65536.0);
    f->noise_q16 = (int32_t)lround(noise * 65536.0);
    f->dropped = f->corrupted = f->inserted = 0;
}

/* in[0..n) as it arrives after the damage; out has room for 2n bytes. */
static size_t wire_fault_apply(wire_fault_t *f, const uint8_t *in, size_t n, uint8_t *out)
{
    if (f->drop_q16 == 0 && f->corrupt_q16 == 0 && f->noise_q16 == 0) {
        memcpy(out, in, n);
        return n;
    }
    size_t o = 0;
    for (size_t i = 0; i < n; i++) {
        if (rng_chance_q16(&f->rng, f->drop_q16)) {
            f->dropped++;
            continue;
        }
        uint8_t b = in[i];
        if (rng_chance_q16(&f->rng, f->corrupt_q16)) {
            b ^= (uint8_t)(1u + rng_below(&f->rng, 255)); /* a non-zero pattern: the byte changes */
            f->corrupted++;
        }
        out[o++] = b;
        if (rng_chance_q16(&f->rng, f->noise_q16)) {
            out[o++] = (uint8_t)rng_below(&f->rng, 256);
            f->inserted++;
        }
    }
    return o;
}

static int write_all(int fd, const uint8_t *p, size_t n)
{
    while (n > 0) {
        ssize_t k = write(fd, p, n);
        if (k < 0 && errno == EINTR) { continue; }
        if (k <= 0) { return -1; }
        p += k;
        n -= (size_t)k;
    }
    return 0;
}

static void send_frame(bridge_t *b, const uint8_t *frame, size_t len)
{
    uint8_t damaged[2 * APQ_FRAME_MAX_WIRE];
    size_t n = wire_fault_apply(&b->wire_tx, frame, len, damaged);
    b->frames_sent++;
    if (write_all(b->fd, damaged, n) != 0 && !b->fatal) {
        fprintf(stderr, "%s: robot %u: writing to the serial line failed: %s\n", b->prog, b->config.robot_id,
                strerror(errno));
        b->fatal = 1;
    }
}

static size_t frame_of(const uint8_t *payload, size_t len, uint8_t *frame)
{
    return apq_frame_encode(payload, len, frame, APQ_FRAME_MAX_WIRE);
}

/* ---- QEMU ---------------------------------------------------------------------- */

/* PROG itself if it names a path, else the first match in PATH. */
static int find_program(const char *prog, char *out, size_t cap)
{
    if (strchr(prog, '/')) {
        snprintf(out, cap, "%s", prog);
        return access(out, X_OK) == 0;
    }
    const char *path = getenv("PATH");
    if (!path) { path = "/usr/local/bin:/usr/bin:/bin"; }
    while (*path) {
        size_t len = strcspn(path, ":");
        if (len > 0 && (size_t)snprintf(out, cap, "%.*s/%s", (int)len, path, prog) < cap && access(out, X_OK) == 0) {
            return 1;
        }
        path += len + (path[len] == ':');
    }
    return 0;
}

static void qemu_forward_stderr(bridge_t *b)
{
    if (b->qemu_err_fd < 0) { return; }
    char buf[256];
    ssize_t n = read(b->qemu_err_fd, buf, sizeof buf);
    if (n <= 0) {
        if (n == 0 || (errno != EINTR && errno != EAGAIN)) {
            close(b->qemu_err_fd);
            b->qemu_err_fd = -1;
        }
        return;
    }
    for (ssize_t i = 0; i < n; i++) {
        b->qemu_line[b->qemu_line_len++] = buf[i];
        if (buf[i] == '\n' || b->qemu_line_len == sizeof b->qemu_line - 1) {
            fprintf(stderr, "qemu: %.*s%s", (int)b->qemu_line_len, b->qemu_line, buf[i] == '\n' ? "" : "\n");
            b->qemu_line_len = 0;
        }
    }
}

/* 1 when QEMU has exited (its status in qemu_status). */
static int qemu_exited(bridge_t *b)
{
    if (b->qemu_pid <= 0) { return 0; }
    int st;
    pid_t r = waitpid(b->qemu_pid, &st, WNOHANG);
    if (r == b->qemu_pid) {
        b->qemu_status = st;
        b->qemu_pid = -1;
        return 1;
    }
    return 0;
}

static void describe_status(int st, char *out, size_t cap)
{
    if (WIFEXITED(st)) { snprintf(out, cap, "exited with code %d", WEXITSTATUS(st)); }
    else if (WIFSIGNALED(st)) { snprintf(out, cap, "was killed by signal %d", WTERMSIG(st)); }
    else { snprintf(out, cap, "stopped"); }
}

/* Start QEMU with the image, its USART1 a unix socket chardev that QEMU
 * connects to; returns the connected socket or -1 (message printed). */
static int start_qemu(bridge_t *b, const char *qemu, const char *image)
{
    /* A socket path has at most 107 bytes: a long TMPDIR falls back to /tmp. */
    const char *tmp = getenv("TMPDIR");
    char dirbuf[96];
    if (!tmp || !*tmp || strlen(tmp) > 60) { tmp = "/tmp"; }
    snprintf(dirbuf, sizeof dirbuf, "%s/apq_bridge.XXXXXX", tmp);
    if (!mkdtemp(dirbuf)) {
        fprintf(stderr, "%s: cannot create a directory for the serial socket: %s\n", b->prog, strerror(errno));
        return -1;
    }
    struct sockaddr_un addr = {.sun_family = AF_UNIX};
    snprintf(addr.sun_path, sizeof addr.sun_path, "%s/uart", dirbuf);
    int lfd = socket(AF_UNIX, SOCK_STREAM, 0);
    if (lfd < 0 || bind(lfd, (struct sockaddr *)&addr, sizeof addr) != 0 || listen(lfd, 1) != 0) {
        fprintf(stderr, "%s: cannot listen on %s: %s\n", b->prog, addr.sun_path, strerror(errno));
        if (lfd >= 0) { close(lfd); }
        rmdir(dirbuf);
        return -1;
    }
    fcntl(lfd, F_SETFD, FD_CLOEXEC);
    char chardev[300], kernel[1100];
    snprintf(chardev, sizeof chardev, "socket,id=uart,path=%s", addr.sun_path);
    snprintf(kernel, sizeof kernel, "%s", image);
    /* netduinoplus2: an STM32F405, the F407's core and memory map; its
     * first -serial is USART1 (QEMU hw/arm/stm32f405_soc.c). */
    char *argv[] = {(char *)qemu, "-M", "netduinoplus2", "-nodefaults", "-display", "none",
                    "-chardev", chardev, "-serial", "chardev:uart", "-kernel", kernel, NULL};
    int errpipe[2];
    if (pipe(errpipe) != 0) {
        fprintf(stderr, "%s: pipe: %s\n", b->prog, strerror(errno));
        close(lfd);
        unlink(addr.sun_path);
        rmdir(dirbuf);
        return -1;
    }
    pid_t parent = getpid();
    pid_t pid = fork();
    if (pid == 0) {
        /* QEMU must not outlive the bridge, even a bridge killed with SIGKILL. */
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (getppid() != parent) { _exit(1); }
        int null = open("/dev/null", O_RDWR);
        if (null >= 0) {
            dup2(null, 0);
            dup2(null, 1);
        }
        dup2(errpipe[1], 2);
        close(errpipe[0]);
        close(errpipe[1]);
        execv(qemu, argv);
        fprintf(stderr, "cannot run %s: %s\n", qemu, strerror(errno));
        _exit(127);
    }
    close(errpipe[1]);
    if (pid < 0) {
        fprintf(stderr, "%s: fork: %s\n", b->prog, strerror(errno));
        close(errpipe[0]);
        close(lfd);
        unlink(addr.sun_path);
        rmdir(dirbuf);
        return -1;
    }
    b->qemu_pid = pid;
    b->qemu_err_fd = errpipe[0];
    fcntl(b->qemu_err_fd, F_SETFL, O_NONBLOCK);
    int fd = -1;
    double deadline = proc_now() + 10.0;
    while (fd < 0) {
        struct pollfd p[2] = {{.fd = lfd, .events = POLLIN}, {.fd = b->qemu_err_fd, .events = POLLIN}};
        int rc = poll(p, b->qemu_err_fd >= 0 ? 2 : 1, 100);
        if (rc > 0 && (p[1].revents & (POLLIN | POLLHUP))) { qemu_forward_stderr(b); }
        if (rc > 0 && (p[0].revents & POLLIN)) {
            fd = accept(lfd, NULL, NULL);
            if (fd < 0 && errno != EINTR) {
                fprintf(stderr, "%s: accept: %s\n", b->prog, strerror(errno));
                break;
            }
        }
        if (fd < 0 && qemu_exited(b)) {
            while (b->qemu_err_fd >= 0) { qemu_forward_stderr(b); }
            char how[80];
            describe_status(b->qemu_status, how, sizeof how);
            fprintf(stderr, "%s: %s %s before it connected the robot's serial port (its messages are above, "
                            "prefixed qemu:)\n", b->prog, qemu, how);
            break;
        }
        if (fd < 0 && (proc_now() > deadline || proc_stop_requested)) {
            fprintf(stderr, "%s: %s did not connect the robot's serial port within 10 s\n", b->prog, qemu);
            break;
        }
    }
    close(lfd);
    unlink(addr.sun_path); /* connected (or failed): nothing is left in the file system */
    rmdir(dirbuf);
    if (fd >= 0) { fcntl(fd, F_SETFD, FD_CLOEXEC); }
    return fd;
}

/* End QEMU: SIGTERM, then SIGKILL if it lingers. */
static void stop_qemu(bridge_t *b)
{
    if (b->qemu_pid <= 0) { return; }
    if (b->qemu_err_fd >= 0) {
        close(b->qemu_err_fd); /* its "terminating on signal" line is not news */
        b->qemu_err_fd = -1;
    }
    kill(b->qemu_pid, SIGTERM);
    for (int i = 0; i < 300 && !qemu_exited(b); i++) {
        struct timespec ts = {0, 10 * 1000 * 1000};
        nanosleep(&ts, NULL);
    }
    if (b->qemu_pid > 0) {
        kill(b->qemu_pid, SIGKILL);
        waitpid(b->qemu_pid, &b->qemu_status, 0);
        b->qemu_pid = -1;
    }
}

/* A board: the serial device, raw 8N1 at the given baud rate. */
static int open_device(bridge_t *b, const char *path, long baud)
{
    static const struct { long baud; speed_t code; } speeds[] = {
        {9600, B9600}, {19200, B19200}, {38400, B38400}, {57600, B57600}, {115200, B115200},
        {230400, B230400}, {460800, B460800}, {921600, B921600}};
    speed_t code = 0;
    for (size_t i = 0; i < sizeof speeds / sizeof speeds[0]; i++) {
        if (speeds[i].baud == baud) { code = speeds[i].code; }
    }
    if (code == 0) {
        fprintf(stderr, "%s: --baud %ld is not one of 9600 19200 38400 57600 115200 230400 460800 921600\n",
                b->prog, baud);
        return -1;
    }
    int fd = open(path, O_RDWR | O_NOCTTY);
    if (fd < 0) {
        fprintf(stderr, "%s: cannot open the serial device %s: %s\n", b->prog, path, strerror(errno));
        return -1;
    }
    struct termios t;
    if (tcgetattr(fd, &t) != 0) {
        fprintf(stderr, "%s: %s is not a serial device: %s\n", b->prog, path, strerror(errno));
        close(fd);
        return -1;
    }
    t.c_iflag &= ~(tcflag_t)(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF);
    t.c_oflag &= ~(tcflag_t)OPOST;
    t.c_lflag &= ~(tcflag_t)(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
    t.c_cflag &= ~(tcflag_t)(CSIZE | PARENB | CSTOPB);
    t.c_cflag |= CS8 | CREAD | CLOCAL;
    t.c_cc[VMIN] = 1;
    t.c_cc[VTIME] = 0;
    cfsetispeed(&t, code);
    cfsetospeed(&t, code);
    if (tcsetattr(fd, TCSANOW, &t) != 0) {
        fprintf(stderr, "%s: cannot set %s to %ld 8N1 raw: %s\n", b->prog, path, baud, strerror(errno));
        close(fd);
        return -1;
    }
    tcflush(fd, TCIOFLUSH);
    fcntl(fd, F_SETFD, FD_CLOEXEC);
    return fd;
}

/* ---- LCM side -------------------------------------------------------------------- */

static void publish_faulty(bridge_t *b, const char *channel, const void *data, int len)
{
    for (int n = proc_fault_copies(&b->fault_tx); n > 0; n--) {
        lcm_publish(b->lcm[PROC_BUS_ANSWER], channel, data, (unsigned)len);
    }
}

static void send_action(bridge_t *b, int64_t seq, uint8_t action)
{
    apq_action_t msg = {.run_id = b->run_id, .seq = seq, .robot_id = (int8_t)b->config.robot_id,
                        .action = (int8_t)action};
    uint8_t buf[64];
    int len = apq_action_t_encode(buf, 0, (int)sizeof buf, &msg);
    publish_faulty(b, b->ch_action, buf, len);
}

static void send_report(bridge_t *b, const apq_wire_report_t *r)
{
    apq_robot_report_t m;
    memset(&m, 0, sizeof m);
    m.run_id = b->run_id;
    m.seq = r->seq;
    m.robot_id = (int8_t)b->config.robot_id;
    m.init = b->config.informed ? APQ_ROBOT_REPORT_T_INIT_INFORMED : APQ_ROBOT_REPORT_T_INIT_UNINFORMED;
    m.q_checksum = r->q_checksum;
    m.updates = (int64_t)r->updates;
    m.steps_answered = (int64_t)r->steps_answered;
    m.duplicates = (int64_t)r->duplicates;
    m.dropped_undecodable = (int64_t)b->dropped_undecodable;
    m.dropped_foreign = (int64_t)b->dropped_foreign;
    m.dropped_stale = (int64_t)(r->dropped_stale + r->dropped_invalid);
    m.alpha0_q16 = b->ack.config.alpha0_q16;
    m.epsilon0_q16 = b->ack.config.epsilon0_q16;
    m.gamma_q16 = b->ack.gamma_q16;
    m.alpha_decay_trials = (int32_t)b->ack.config.alpha_decay_trials;
    m.epsilon_decay_trials = (int32_t)b->ack.config.epsilon_decay_trials;
    m.history_len = b->ack.history_len;
    m.sample_len = b->ack.config.sample_len;
    m.seed = (int64_t)b->ack.config.run_seed;
    /* The image's store account, as robot_main.c fills it from apq_store_stats. */
    m.store = r->store == APQ_WIRE_STORE_SPARSE  ? APQ_ROBOT_REPORT_T_STORE_SPARSE
              : r->store == APQ_WIRE_STORE_DENSE ? APQ_ROBOT_REPORT_T_STORE_DENSE
                                                 : APQ_ROBOT_REPORT_T_STORE_UNKNOWN;
    m.store_capacity = (int32_t)r->store_capacity;
    m.store_used = (int32_t)r->store_used;
    m.skipped_updates = (int64_t)r->skipped_updates;
    m.agent_bytes = (int64_t)r->agent_bytes;
    uint8_t buf[256];
    int len = apq_robot_report_t_encode(buf, 0, (int)sizeof buf, &m);
    publish_faulty(b, b->ch_robot, buf, len);
}

static void forward_step(bridge_t *b, int64_t seq, const apq_obs_t *obs, double now)
{
    uint8_t payload[APQ_WIRE_STEP_LEN];
    b->inflight_len = frame_of(payload, apq_wire_encode_step(payload, seq, obs), b->inflight_frame);
    b->inflight_seq = seq;
    b->inflight_sent = now;
    send_frame(b, b->inflight_frame, b->inflight_len);
}

static void on_step_message(bridge_t *b, const lcm_recv_buf_t *rbuf)
{
    apq_step_t msg;
    if (apq_step_t_decode(rbuf->data, 0, (int)rbuf->data_size, &msg) < 0) {
        b->dropped_undecodable++;
        return;
    }
    if (msg.run_id != b->run_id) {
        b->dropped_foreign++;
        return;
    }
    if ((uint32_t)msg.map_hash != b->ack.map_hash) {
        fprintf(stderr, "%s: robot %u: the simulator runs a map with hash 0x%08x, the robot image was built for "
                        "a %ux%u map (hash 0x%08x); build the image for the simulator's map\n",
                b->prog, b->config.robot_id, (unsigned)msg.map_hash, b->ack.map_width, b->ack.map_height,
                (unsigned)b->ack.map_hash);
        b->fatal = 2;
        return;
    }
    double now = proc_now();
    b->got_step = 1;
    b->last_message = now;
    /* The simulator re-sends every few ms while the image is still working
     * on the step (or the line lost it): those wait for the serial re-send. */
    if (msg.seq == b->inflight_seq && now - b->inflight_sent < b->resend_s) {
        b->sim_resends_absorbed++;
        return;
    }
    apq_obs_t obs = {.trial = (uint32_t)msg.trial, .mode = (uint8_t)msg.mode, .flags = (uint8_t)msg.flags};
    for (int i = 0; i < 2; i++) {
        obs.pos[i] = (uint16_t)msg.pos[i];
        obs.last_action[i] = (uint8_t)msg.last_action[i];
        obs.reward[i] = msg.reward_q16[i];
    }
    forward_step(b, msg.seq, &obs, now);
}

static void on_step(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    (void)channel;
    bridge_t *b = user;
    for (int n = proc_fault_copies(&b->fault_rx); n > 0 && !b->fatal; n--) { on_step_message(b, rbuf); }
}

/* ---- frames from the image ---------------------------------------------------------- */

static void on_payload(bridge_t *b, const uint8_t *p, size_t n)
{
    int type = apq_wire_type(p, n);
    if (type == -1) { b->bad_type++; return; }
    if (type == -2) { b->bad_len++; return; }
    int64_t seq;
    uint8_t action;
    apq_wire_report_t r;
    if (apq_wire_decode_action(p, n, &seq, &action) == 0) {
        if (seq == b->inflight_seq) { b->inflight_seq = 0; }
        send_action(b, seq, action);
    } else if (apq_wire_decode_report(p, n, &r) == 0) {
        if (r.seq == b->inflight_seq) { b->inflight_seq = 0; }
        b->report = r;
        b->have_report = 1;
        b->shutdown_seen = 1;
        send_report(b, &r);
    } else if (p[0] != APQ_WIRE_ACK) { /* a late ACK answers a re-sent CONFIG: not an error */
        b->bad_type++; /* a CONFIG or STEP: only the bridge sends those */
    }
}

/* Read what the line has; 0, or -1 at its end (QEMU gone, board unplugged). */
static int read_line(bridge_t *b, void (*handle)(bridge_t *, const uint8_t *, size_t))
{
    uint8_t buf[512], damaged[1024];
    ssize_t n = read(b->fd, buf, sizeof buf);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) { return 0; }
    if (n <= 0) { return -1; }
    size_t m = wire_fault_apply(&b->wire_rx, buf, (size_t)n, damaged);
    for (size_t i = 0; i < m; i++) {
        const uint8_t *payload;
        size_t len = apq_frame_dec_push(&b->dec, damaged[i], &payload);
        if (len > 0) { handle(b, payload, len); }
    }
    return 0;
}

static int same_config(const apq_wire_config_t *a, const apq_wire_config_t *c)
{
    return a->version == c->version && a->robot_id == c->robot_id && a->informed == c->informed &&
           a->sample_len == c->sample_len && a->alpha0_q16 == c->alpha0_q16 &&
           a->alpha_decay_trials == c->alpha_decay_trials && a->epsilon0_q16 == c->epsilon0_q16 &&
           a->epsilon_decay_trials == c->epsilon_decay_trials && a->run_seed == c->run_seed;
}

static void on_boot_payload(bridge_t *b, const uint8_t *p, size_t n)
{
    apq_wire_ack_t ack;
    if (apq_wire_decode_ack(p, n, &ack) != 0) {
        b->bad_type++;
        return;
    }
    if (ack.status == APQ_WIRE_OK && same_config(&ack.config, &b->config)) {
        b->ack = ack;
        b->ack_state = 1;
    } else if (ack.status != APQ_WIRE_OK) {
        static const char *why[] = {"", "it speaks another serial protocol version (rebuild the image and the bridge)",
                                    "it refused the parameters (robot id, alpha0, epsilon0, sample size)",
                                    "it is already configured for another run (restart it)"};
        fprintf(stderr, "%s: robot %u: the robot image refused the configuration: %s\n", b->prog,
                b->config.robot_id, ack.status < 4 ? why[ack.status] : "unknown status");
        b->ack_state = 2;
    }
}

/* CONFIG until the image answers; 0 ok, else the exit code. */
static int configure(bridge_t *b, double timeout)
{
    uint8_t payload[APQ_WIRE_CONFIG_LEN], frame[APQ_FRAME_MAX_WIRE];
    size_t len = frame_of(payload, apq_wire_encode_config(payload, &b->config), frame);
    double deadline = proc_now() + timeout, next = 0;
    while (b->ack_state == 0 && !b->fatal && !proc_stop_requested) {
        double now = proc_now();
        if (now > deadline) {
            fprintf(stderr, "%s: robot %u: the image did not answer its configuration within %.1f s "
                            "(is it the serial robot image apq_robot_uart.elf?)\n",
                    b->prog, b->config.robot_id, timeout);
            return 1;
        }
        if (now >= next) {
            send_frame(b, frame, len);
            next = now + 0.1;
        }
        struct pollfd p[2] = {{.fd = b->fd, .events = POLLIN}, {.fd = b->qemu_err_fd, .events = POLLIN}};
        int rc = poll(p, b->qemu_err_fd >= 0 ? 2 : 1, 20);
        if (rc > 0 && (p[1].revents & (POLLIN | POLLHUP))) { qemu_forward_stderr(b); }
        if (rc > 0 && (p[0].revents & (POLLIN | POLLHUP | POLLERR)) && read_line(b, on_boot_payload) != 0) {
            fprintf(stderr, "%s: robot %u: the serial line closed during start-up\n", b->prog, b->config.robot_id);
            return 1;
        }
    }
    if (b->ack_state == 2) { return 2; }
    return b->ack_state == 1 ? 0 : 1;
}

/* ---- main ---------------------------------------------------------------------- */

int main(int argc, char **argv)
{
    const char *prog = argv[0];
    static bridge_t b;
    b.prog = prog;
    b.qemu_err_fd = -1;
    b.fd = -1;
    const proc_cli_t cli = {.scope = PROC_BRIDGE, .prog = prog, .usage = usage};
    proc_values_t v;
    int prc = proc_params_parse(&cli, argc, argv, &v);
    if (prc != PROC_PARSE_OK) { return prc == PROC_PARSE_HELP ? 0 : 2; }
    const int64_t id = v.v[PP_ID].i64, run_id = v.v[PP_RUN_ID].i64, baud = v.v[PP_BAUD].i64;
    const char *url = v.v[PP_LCM_URL].text, *prefix = v.v[PP_PREFIX].text, *qemu = v.v[PP_QEMU].text;
    const char *image = v.v[PP_IMAGE].given ? v.v[PP_IMAGE].text : NULL;
    const char *device = v.v[PP_DEVICE].given ? v.v[PP_DEVICE].text : NULL;
    const double idle_timeout = v.v[PP_IDLE_TIMEOUT].real, boot_timeout = v.v[PP_BOOT_TIMEOUT].real;
    const double resend_ms = v.v[PP_SERIAL_RESEND_MS].real, drop_rate = v.v[PP_DROP_RATE].real,
                 dup_rate = v.v[PP_DUP_RATE].real, wire_drop = v.v[PP_WIRE_DROP_RATE].real,
                 wire_corrupt = v.v[PP_WIRE_CORRUPT_RATE].real, wire_noise = v.v[PP_WIRE_NOISE_RATE].real;
    const uint64_t fault_seed = v.v[PP_FAULT_SEED].u64, wire_seed = v.v[PP_WIRE_FAULT_SEED].u64;
    b.quiet = v.v[PP_QUIET].flag;
    proc_buses_t buses;
    if (proc_params_robot_buses(&v, url, &buses, prog) != 0) { return 2; }
    if (!image == !device) {
        fprintf(stderr, "%s: give the robot image to run under QEMU (--image ELF) or a board's serial device "
                        "(--device TTY), not both\n", prog);
        return 2;
    }
    char qemu_path[1024] = "";
    if (image) {
        struct stat st;
        if (stat(image, &st) != 0 || !S_ISREG(st.st_mode) || access(image, R_OK) != 0) {
            fprintf(stderr, "%s: the robot image %s is missing or unreadable; build it with "
                            "`make qemu-robot MAP=<map>` (build/arm/<map>/apq_robot_uart.elf)\n", prog, image);
            return 2;
        }
        if (!find_program(qemu, qemu_path, sizeof qemu_path)) {
            fprintf(stderr, "%s: %s not found%s; install it with `make qemu-arm-tool` "
                            "(Debian package qemu-system-arm) or name it with --qemu PROG\n",
                    prog, qemu, strchr(qemu, '/') ? " or not executable" : " in PATH");
            return 2;
        }
    }
    b.run_id = run_id;
    b.resend_s = resend_ms / 1000.0;
    /* The robot's learning parameters, as apq_robot converts them (proc_params_to_agent). */
    b.config = (apq_wire_config_t){.version = APQ_WIRE_VERSION, .robot_id = (uint8_t)id,
                                   .informed = (uint8_t)(v.v[PP_INIT_ROBOT].choice == 0), /* informed|uninformed */
                                   .sample_len = (uint8_t)v.v[PP_SAMPLE].i64,
                                   .alpha0_q16 = proc_q16(v.v[PP_ALPHA0].real),
                                   .alpha_decay_trials = (uint32_t)v.v[PP_ALPHA_DECAY].i64,
                                   .epsilon0_q16 = proc_q16(v.v[PP_EPSILON0].real),
                                   .epsilon_decay_trials = (uint32_t)v.v[PP_EPSILON_DECAY].i64,
                                   .run_seed = v.v[PP_SEED].u64};
    proc_fault_init(&b.fault_tx, drop_rate, dup_rate, fault_seed * 4 + 2 * (uint64_t)id);
    proc_fault_init(&b.fault_rx, drop_rate, dup_rate, fault_seed * 4 + 2 * (uint64_t)id + 1);
    wire_fault_init(&b.wire_tx, wire_drop, wire_corrupt, wire_noise, wire_seed * 4 + 2 * (uint64_t)id);
    wire_fault_init(&b.wire_rx, wire_drop, wire_corrupt, wire_noise, wire_seed * 4 + 2 * (uint64_t)id + 1);
    apq_frame_dec_init(&b.dec);
    signal(SIGPIPE, SIG_IGN); /* a closed line is an error return, not a silent death */
    proc_install_stop_signals();

    if (proc_buses_open(&buses, 1u << PROC_BUS_STEP | 1u << PROC_BUS_ANSWER, b.lcm, prog) != 0) { return 1; }
    b.fd = image ? start_qemu(&b, qemu_path, image) : open_device(&b, device, (long)baud);
    int exit_code = 0;
    if (b.fd < 0) {
        exit_code = 1;
        goto out;
    }
    exit_code = configure(&b, boot_timeout);
    if (exit_code != 0 || proc_stop_requested) { goto out; }

    char ch_step[96];
    snprintf(ch_step, sizeof ch_step, "%sSTEP", prefix);
    snprintf(b.ch_action, sizeof b.ch_action, "%sACTION", prefix);
    snprintf(b.ch_robot, sizeof b.ch_robot, "%sROBOT", prefix);
    lcm_subscribe(b.lcm[PROC_BUS_STEP], ch_step, on_step, &b);
    if (!b.quiet) {
        fprintf(stderr, "robot %u: %s image on %s: map %ux%u (hash 0x%08x), %s, seed %" PRIu64 ", %u-bit Q, "
                        "%" PRIu32 " bytes of learning state, listening on %s\n",
                b.config.robot_id, image ? "QEMU netduinoplus2" : "board", image ? image : device, b.ack.map_width,
                b.ack.map_height, (unsigned)b.ack.map_hash, b.config.informed ? "informed" : "uninformed", b.config.run_seed,
                b.ack.q_bits, b.ack.agent_bytes, ch_step);
    }

    double last_hello = 0;
    b.last_message = proc_now();
    int lcm_fd = lcm_get_fileno(b.lcm[PROC_BUS_STEP]);
    while (!proc_stop_requested && !b.fatal) {
        double now = proc_now();
        if (!b.got_step && now - last_hello >= 0.2) {
            send_action(&b, 0, APQ_ACTION_NONE); /* hello: "I am up", as robot_main.c */
            last_hello = now;
        }
        if (b.inflight_seq != 0 && now - b.inflight_sent >= b.resend_s) {
            b.serial_resends++;
            b.inflight_sent = now;
            send_frame(&b, b.inflight_frame, b.inflight_len);
        }
        int wait_ms = 100;
        if (b.inflight_seq != 0) {
            double left = b.inflight_sent + b.resend_s - now;
            wait_ms = left <= 0 ? 0 : (int)(left * 1000.0) + 1;
            if (wait_ms > 100) { wait_ms = 100; }
        }
        struct pollfd p[3] = {{.fd = lcm_fd, .events = POLLIN}, {.fd = b.fd, .events = POLLIN},
                              {.fd = b.qemu_err_fd, .events = POLLIN}};
        int rc = poll(p, b.qemu_err_fd >= 0 ? 3 : 2, wait_ms);
        if (rc < 0 && errno == EINTR) { continue; }
        if (rc < 0) { fprintf(stderr, "%s: poll: %s\n", prog, strerror(errno)); exit_code = 1; break; }
        if (p[2].revents & (POLLIN | POLLHUP)) { qemu_forward_stderr(&b); }
        if ((p[1].revents & (POLLIN | POLLHUP | POLLERR)) && read_line(&b, on_payload) != 0) {
            char how[80] = "closed the serial line";
            if (image) {
                for (int i = 0; i < 100 && !qemu_exited(&b); i++) {
                    struct timespec ts = {0, 10 * 1000 * 1000};
                    nanosleep(&ts, NULL);
                }
                if (b.qemu_pid < 0) { describe_status(b.qemu_status, how, sizeof how); }
            }
            fprintf(stderr, "%s: robot %u: %s %s during the run\n", prog, b.config.robot_id,
                    image ? qemu : device, how);
            exit_code = 1;
            break;
        }
        if ((p[0].revents & POLLIN) && lcm_handle(b.lcm[PROC_BUS_STEP]) != 0) {
            fprintf(stderr, "%s: robot %u: LCM receive failed\n", prog, b.config.robot_id);
            exit_code = 1;
            break;
        }
        now = proc_now();
        /* After SHUTDOWN, keep answering re-sends until the simulator goes quiet. */
        if (b.shutdown_seen && now - b.last_message > 1.0) { break; }
        if (now - b.last_message > idle_timeout) {
            fprintf(stderr, "%s: robot %u: no step from the simulator for %.1f s; giving up\n", prog,
                    b.config.robot_id, idle_timeout);
            exit_code = 3;
            break;
        }
    }
    if (b.fatal) { exit_code = b.fatal; }
    if (!b.quiet) {
        const apq_frame_stats_t *s = &b.dec.stats;
        if (b.have_report) {
            const apq_wire_counters_t *w = &b.report.wire;
            fprintf(stderr, "robot %u: %s%" PRIu64 " steps answered, %" PRIu64 " re-sends, %" PRIu64 " updates, "
                            "Q checksum %08x, %s store %" PRIu32 "/%" PRIu32 " states, %" PRIu64 " updates skipped\n",
                    b.config.robot_id, proc_stop_requested ? "stopped by a signal; " : "", b.report.steps_answered,
                    b.report.duplicates, b.report.updates, (unsigned)b.report.q_checksum,
                    b.report.store == APQ_WIRE_STORE_SPARSE ? "sparse" : "dense", b.report.store_used,
                    b.report.store_capacity, b.report.skipped_updates);
            fprintf(stderr, "robot %u: serial: image received %" PRIu32 " frames, dropped %" PRIu32
                            " (crc %" PRIu32 ", cobs %" PRIu32 ", runt %" PRIu32 ", oversize %" PRIu32 ", type %" PRIu32
                            ", length %" PRIu32 ", overrun %" PRIu32 ", before config %" PRIu32 ")\n",
                    b.config.robot_id, w->frames_ok, w->bad_crc + w->bad_cobs + w->runt + w->oversize + w->bad_type +
                    w->bad_len + w->unconfigured, w->bad_crc, w->bad_cobs, w->runt, w->oversize, w->bad_type,
                    w->bad_len, w->uart_overrun, w->unconfigured);
        }
        fprintf(stderr, "robot %u: serial: bridge sent %" PRIu64 " frames (%" PRIu64 " serial re-sends, %" PRIu64
                        " simulator re-sends absorbed), received %" PRIu32 ", dropped %" PRIu64
                        " (crc %" PRIu32 ", cobs %" PRIu32 ", runt %" PRIu32 ", oversize %" PRIu32 ", type %" PRIu64
                        ", length %" PRIu64 "); line faults to the image: %" PRIu64 " dropped, %" PRIu64
                        " corrupted, %" PRIu64 " inserted; from it: %" PRIu64 ", %" PRIu64 ", %" PRIu64 "\n",
                b.config.robot_id, b.frames_sent, b.serial_resends, b.sim_resends_absorbed, s->ok,
                (uint64_t)apq_frame_dropped(s) + b.bad_type + b.bad_len, s->bad_crc, s->bad_cobs, s->runt,
                s->oversize, b.bad_type, b.bad_len, b.wire_tx.dropped, b.wire_tx.corrupted, b.wire_tx.inserted,
                b.wire_rx.dropped, b.wire_rx.corrupted, b.wire_rx.inserted);
    }
out:
    if (b.fd >= 0) { close(b.fd); }
    stop_qemu(&b);
    proc_buses_close(b.lcm);
    return exit_code;
}
