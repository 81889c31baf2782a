/* bridge_main.c - a robot on a serial line, as a robot process of the LCM run.
 *
 * Joins the run as robot N through the host robot's own LCM half
 * (robot_lcm.h: the hello, the answers on <prefix>ACTION and the final
 * account on <prefix>ROBOT on the answer bus, the steps heard on the step bus
 * (proc_util.h), the same run id and seq, the same refusal of another map or
 * of a world with other ROM values than the image's, which its ACK states),
 * but the robot is the Cortex-M4 image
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
 * each direction from its own seeded stream.
 *
 * Signing (apq_wire.h, version 5): with the run's key (--key-file) the
 * bridge sends the image a KEY frame (the key and a counter base, this
 * host's clock in microseconds) before each CONFIG; the serial line is the
 * robot's private link and the key never goes on the LCM bus. Every other
 * frame is then signed, each send and re-send with a new counter: the
 * bridge's as APQ_SIG_SENDER_BRIDGE, and it takes only the image's signed as
 * its robot id; drops are counted on both ends (the image's in its REPORT).
 * Without a key (--insecure) no KEY goes out and the link is unsigned. */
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

#include "apq_frame.h"
#include "apq_robot_report_t.h"
#include "apq_wire.h"
#include "proc_fault.h"
#include "proc_params.h"
#include "proc_util.h"
#include "rng.h"
#include "robot_lcm.h"

/* Seeded damage of the byte stream in one direction. */
typedef struct {
    rng_t rng;
    int32_t drop_q16, corrupt_q16, noise_q16;
    uint64_t dropped, corrupted, inserted;
} wire_fault_t;

typedef struct {
    const char *prog;
    robot_lcm_t rl; /* the run, as every robot process joins it (its fatal: the bridge's too) */
    apq_wire_config_t config;
    apq_wire_ack_t ack;
    wire_fault_t wire_tx, wire_rx;
    /* the line */
    int fd;
    apq_frame_dec_t dec;
    int keyed;                /* the run's key signs the line (rl.sig.keyed) */
    apq_wire_key_t key_msg;   /* what KEY carries */
    apq_sig_tx_t sig_tx;      /* the bridge's signer on the line */
    apq_wire_rx_t sig_rx;     /* the check of the image's frames */
    uint64_t bad_type, bad_len, frames_sent;
    /* QEMU */
    pid_t qemu_pid;
    int qemu_err_fd;
    char qemu_line[512];
    size_t qemu_line_len;
    int qemu_status;
    /* the step in flight */
    int64_t inflight_seq;
    uint8_t inflight_msg[APQ_WIRE_STEP_LEN]; /* unsigned: each send is signed anew */
    double inflight_sent, resend_s;
    uint64_t serial_resends, sim_resends_absorbed;
    int64_t answered_seq; /* the last seq the image answered: the step after it is new */
    uint64_t dropped_undecodable, dropped_foreign;
    apq_wire_report_t report;
    int have_report;
    int ack_state; /* 0 waiting for the image's ACK, 1 accepted, 2 refused */
    int quiet;
    /* the options the run needs after the set-up */
    const char *image, *device, *qemu; /* --image under QEMU, or --device; --qemu */
    char qemu_path[1024];
    long baud;
    double idle_timeout, boot_timeout;
} bridge_t;

/* What bridge_setup returns to let the bridge go on (else the exit status). */
enum { BRIDGE_GO_ON = -1 };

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
    f->drop_q16 = q16_from_double(drop);
    f->corrupt_q16 = q16_from_double(corrupt);
    f->noise_q16 = q16_from_double(noise);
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
    if (write_all(b->fd, damaged, n) != 0 && !b->rl.fatal) {
        fprintf(stderr, "%s: robot %u: writing to the serial line failed: %s\n", b->prog, b->config.robot_id,
                strerror(errno));
        b->rl.fatal = 1;
    }
}

/* Sign (in a keyed run) and send the message msg[0..len): each call signs
 * with the next counter, so a re-send is never taken for a replay. */
static void send_msg(bridge_t *b, const uint8_t *msg, size_t len)
{
    uint8_t payload[APQ_FRAME_MAX_PAYLOAD], frame[APQ_FRAME_MAX_WIRE];
    memcpy(payload, msg, len);
    len = apq_wire_seal(b->keyed ? &b->sig_tx : NULL, payload, len);
    size_t n = apq_frame_encode(payload, len, frame, sizeof frame);
    if (n > 0) { send_frame(b, frame, n); }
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

/* The image's account, as a host robot's port_lcm.c gives it from its agent. */
static void send_report(bridge_t *b, const apq_wire_report_t *r)
{
    const apq_wire_config_t *c = &b->ack.config;
    const robot_lcm_account_t a = {
        .seq = r->seq, .q_checksum = r->q_checksum, .updates = r->updates, .steps_answered = r->steps_answered,
        .duplicates = r->duplicates, .dropped_stale = r->dropped_stale + r->dropped_invalid,
        .informed = b->config.informed, .history_len = b->ack.history_len, .sample_len = c->sample_len,
        .alpha0_q16 = c->alpha0_q16, .epsilon0_q16 = c->epsilon0_q16, .gamma_q16 = b->ack.gamma_q16,
        .alpha_decay_trials = c->alpha_decay_trials, .epsilon_decay_trials = c->epsilon_decay_trials,
        .seed = c->run_seed,
        .store = r->store == APQ_WIRE_STORE_SPARSE   ? APQ_ROBOT_REPORT_T_STORE_SPARSE
                 : r->store == APQ_WIRE_STORE_DENSE  ? APQ_ROBOT_REPORT_T_STORE_DENSE
                 : r->store == APQ_WIRE_STORE_VALUES ? APQ_ROBOT_REPORT_T_STORE_VALUES
                                                     : APQ_ROBOT_REPORT_T_STORE_UNKNOWN,
        .store_capacity = r->store_capacity, .store_used = r->store_used, .skipped_updates = r->skipped_updates,
        .agent_bytes = r->agent_bytes, .value_capacity = r->value_capacity, .values_used = r->values_used};
    /* the serial link's signature counts, both ends, into the record (robot_lcm.h) */
    const apq_wire_counters_t *w = &r->wire;
    const apq_sig_rx_t *g = &b->sig_rx.sig;
    robot_lcm_account_t acc = a;
    acc.serial_sig[APQ_SIG_OK] = w->sig_accepted + g->accepted;
    acc.serial_sig[APQ_SIG_UNSIGNED] = w->sig_unsigned + g->dropped[APQ_SIG_UNSIGNED];
    acc.serial_sig[APQ_SIG_BAD_MAC] = w->sig_bad_mac + g->dropped[APQ_SIG_BAD_MAC];
    acc.serial_sig[APQ_SIG_UNKNOWN_SENDER] = w->sig_unknown_sender + g->dropped[APQ_SIG_UNKNOWN_SENDER];
    acc.serial_sig[APQ_SIG_REPLAYED] = w->sig_replayed + g->dropped[APQ_SIG_REPLAYED];
    robot_lcm_send_report(&b->rl, &acc);
}

static void forward_step(bridge_t *b, int64_t seq, const apq_obs_t *obs, double now)
{
    apq_wire_encode_step(b->inflight_msg, seq, obs);
    b->inflight_seq = seq;
    b->inflight_sent = now;
    send_msg(b, b->inflight_msg, APQ_WIRE_STEP_LEN);
}

/* The steps the last LCM message brought, to the image. */
static void on_steps(bridge_t *b)
{
    int64_t seq;
    apq_obs_t obs;
    while (robot_lcm_next_step(&b->rl, b->answered_seq, &seq, &obs)) {
        double now = proc_now();
        /* The simulator re-sends every few ms while the image is still working
         * on the step (or the line lost it): those wait for the serial re-send. */
        if (seq == b->inflight_seq && now - b->inflight_sent < b->resend_s) {
            b->sim_resends_absorbed++;
            continue;
        }
        forward_step(b, seq, &obs, now);
    }
}

/* ---- frames from the image ---------------------------------------------------------- */

/* The message in a payload from the image (its length, the trailer cut
 * off), 0 when it is dropped (and counted). */
static size_t open_payload(bridge_t *b, const uint8_t *p, size_t n)
{
    size_t len = 0;
    int type = apq_wire_rx_open(&b->sig_rx, p, n, &len);
    if (type == APQ_WIRE_RX_BAD_TYPE || type == APQ_WIRE_KEY) { b->bad_type++; return 0; } /* only the bridge sends KEY */
    if (type == APQ_WIRE_RX_BAD_LEN) { b->bad_len++; return 0; }
    return type < 0 ? 0 : len; /* a signature drop or a signed frame without a key: in sig_rx */
}

static void on_payload(bridge_t *b, const uint8_t *p, size_t n)
{
    if ((n = open_payload(b, p, n)) == 0) { return; }
    int64_t seq;
    uint8_t action;
    apq_wire_report_t r;
    if (apq_wire_decode_action(p, n, &seq, &action) == 0) {
        if (seq == b->inflight_seq) { b->inflight_seq = 0; }
        if (seq > b->answered_seq) { b->answered_seq = seq; }
        robot_lcm_send_action(&b->rl, seq, action);
    } else if (apq_wire_decode_report(p, n, &r) == 0) {
        if (r.seq == b->inflight_seq) { b->inflight_seq = 0; }
        if (r.seq > b->answered_seq) { b->answered_seq = r.seq; }
        b->report = r;
        b->have_report = 1;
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
    if ((n = open_payload(b, p, n)) == 0) { return; }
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

/* The key of the line: the run's, and a counter base above every counter
 * of an earlier boot of the image (this host's clock in microseconds). */
static void key_line(bridge_t *b)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    b->key_msg.key = b->rl.sig.tx.key;
    b->key_msg.counter_base = (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
    apq_sig_tx_init(&b->sig_tx, &b->key_msg.key, APQ_SIG_SENDER_BRIDGE, b->key_msg.counter_base);
    apq_wire_rx_key(&b->sig_rx, &b->key_msg.key, APQ_SIG_SENDER_BIT(b->config.robot_id), b->key_msg.counter_base);
}

/* KEY (keyed runs) and CONFIG until the image answers; 0 ok, else the exit code. */
static int configure(bridge_t *b, double timeout)
{
    uint8_t config[APQ_WIRE_CONFIG_LEN], key[APQ_WIRE_KEY_LEN], frame[APQ_FRAME_MAX_WIRE];
    apq_wire_encode_config(config, &b->config);
    size_t key_len = 0;
    if (b->keyed) {
        key_line(b);
        key_len = apq_frame_encode(key, apq_wire_encode_key(key, &b->key_msg), frame, sizeof frame);
    }
    double deadline = proc_now() + timeout, next = 0;
    while (b->ack_state == 0 && !b->rl.fatal && !proc_stop_requested) {
        double now = proc_now();
        if (now > deadline) {
            fprintf(stderr, "%s: robot %u: the image did not answer its %sconfiguration within %.1f s "
                            "(is it the serial robot image apq_robot_uart.elf, of serial wire version %d?)\n",
                    b->prog, b->config.robot_id, b->keyed ? "key and " : "", timeout, APQ_WIRE_VERSION);
            return 1;
        }
        if (now >= next) {
            if (key_len > 0) { send_frame(b, frame, key_len); } /* the key goes on the serial line only */
            send_msg(b, config, sizeof config);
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

/* ---- the bridge's life ------------------------------------------------------------ */

/* The options: the image or the device, the image's CONFIG, the faults of
 * LCM and of the line; BRIDGE_GO_ON, or the exit status (0 after --help). */
static int bridge_setup(bridge_t *b, proc_values_t *v, proc_buses_t *buses, int argc, char **argv)
{
    const char *prog = b->prog = argv[0];
    b->qemu_err_fd = -1;
    b->fd = -1;
    const proc_cli_t cli = {.scope = PROC_BRIDGE, .prog = prog, .usage = usage};
    int prc = proc_params_parse(&cli, argc, argv, v);
    if (prc != PROC_PARSE_OK) { return prc == PROC_PARSE_HELP ? 0 : 2; }
    const int64_t id = v->v[PP_ID].i64;
    b->qemu = v->v[PP_QEMU].text;
    b->image = v->v[PP_IMAGE].given ? v->v[PP_IMAGE].text : NULL;
    b->device = v->v[PP_DEVICE].given ? v->v[PP_DEVICE].text : NULL;
    b->baud = (long)v->v[PP_BAUD].i64;
    b->idle_timeout = v->v[PP_IDLE_TIMEOUT].real;
    b->boot_timeout = v->v[PP_BOOT_TIMEOUT].real;
    b->resend_s = v->v[PP_SERIAL_RESEND_MS].real / 1000.0;
    b->quiet = v->v[PP_QUIET].flag;
    if (proc_params_robot_buses(v, v->v[PP_LCM_URL].text, buses, prog) != 0) { return 2; }
    if (!b->image == !b->device) {
        fprintf(stderr, "%s: give the robot image to run under QEMU (--image ELF) or a board's serial device "
                        "(--device TTY), not both\n", prog);
        return 2;
    }
    if (b->image) {
        struct stat st;
        if (stat(b->image, &st) != 0 || !S_ISREG(st.st_mode) || access(b->image, R_OK) != 0) {
            fprintf(stderr, "%s: the robot image %s is missing or unreadable; build it with "
                            "`make qemu-robot MAP=<map>` (build/arm/<map>/apq_robot_uart.elf)\n", prog, b->image);
            return 2;
        }
        if (!find_program(b->qemu, b->qemu_path, sizeof b->qemu_path)) {
            fprintf(stderr, "%s: %s not found%s; install it with `make qemu-arm-tool` "
                            "(Debian package qemu-system-arm) or name it with --qemu PROG\n",
                    prog, b->qemu, strchr(b->qemu, '/') ? " or not executable" : " in PATH");
            return 2;
        }
    }
    /* The run's key (proc_key.h): the LCM side signs and verifies with it. */
    if (proc_sig_from_options(v, prog, &b->rl.sig) != 0) { return 2; }
    b->rl.run_id = v->v[PP_RUN_ID].i64;
    b->rl.robot_id = (uint8_t)id;
    b->rl.dropped_undecodable = &b->dropped_undecodable;
    b->rl.dropped_foreign = &b->dropped_foreign;
    snprintf(b->rl.who, sizeof b->rl.who, "%s: robot %u", prog, (unsigned)id);
    /* The robot's learning parameters, as apq_robot converts them (proc_params_to_agent). */
    b->config = (apq_wire_config_t){.version = APQ_WIRE_VERSION, .robot_id = (uint8_t)id,
                                    .informed = (uint8_t)(v->v[PP_INIT_ROBOT].choice == 0), /* informed|uninformed */
                                    .sample_len = (uint8_t)v->v[PP_SAMPLE].i64,
                                    .alpha0_q16 = q16_from_double(v->v[PP_ALPHA0].real),
                                    .alpha_decay_trials = (uint32_t)v->v[PP_ALPHA_DECAY].i64,
                                    .epsilon0_q16 = q16_from_double(v->v[PP_EPSILON0].real),
                                    .epsilon_decay_trials = (uint32_t)v->v[PP_EPSILON_DECAY].i64,
                                    .run_seed = v->v[PP_SEED].u64};
    const double drop_rate = v->v[PP_DROP_RATE].real, dup_rate = v->v[PP_DUP_RATE].real,
                 wire_drop = v->v[PP_WIRE_DROP_RATE].real, wire_corrupt = v->v[PP_WIRE_CORRUPT_RATE].real,
                 wire_noise = v->v[PP_WIRE_NOISE_RATE].real;
    const uint64_t fault_seed = v->v[PP_FAULT_SEED].u64, wire_seed = v->v[PP_WIRE_FAULT_SEED].u64;
    proc_fault_init(&b->rl.fault_tx, drop_rate, dup_rate, fault_seed * 4 + 2 * (uint64_t)id);
    proc_fault_init(&b->rl.fault_rx, drop_rate, dup_rate, fault_seed * 4 + 2 * (uint64_t)id + 1);
    wire_fault_init(&b->wire_tx, wire_drop, wire_corrupt, wire_noise, wire_seed * 4 + 2 * (uint64_t)id);
    wire_fault_init(&b->wire_rx, wire_drop, wire_corrupt, wire_noise, wire_seed * 4 + 2 * (uint64_t)id + 1);
    apq_frame_dec_init(&b->dec);
    apq_wire_rx_init(&b->sig_rx);
    b->keyed = b->rl.sig.keyed;
    return BRIDGE_GO_ON;
}

/* The image answered its CONFIG: the run's steps must be of the map and the
 * world it was built for, as a host robot's are of its built-in ones. */
static void bridge_join(bridge_t *b)
{
    b->rl.map_hash = b->ack.map_hash;
    b->rl.num_robots = b->ack.num_robots; /* the image's build: the robots of its map */
    snprintf(b->rl.built_for, sizeof b->rl.built_for, "the robot image was built for a %ux%u map", b->ack.map_width,
             b->ack.map_height);
    b->rl.rebuild = "build the image for the simulator's map";
    b->rl.rom = (apq_rom_values_t){b->ack.gamma_q16, b->ack.success_q16, b->ack.reward_step_q16};
    robot_lcm_listen(&b->rl);
    if (!b->quiet) {
        fprintf(stderr, "robot %u: %s image on %s: map %ux%u (hash 0x%08x), %s, seed %" PRIu64 ", %u-bit Q, "
                        "%" PRIu32 " bytes of learning state, listening on %s\n",
                b->config.robot_id, b->image ? "QEMU netduinoplus2" : "board", b->image ? b->image : b->device,
                b->ack.map_width, b->ack.map_height, (unsigned)b->ack.map_hash,
                b->config.informed ? "informed" : "uninformed", b->config.run_seed, b->ack.q_bits, b->ack.agent_bytes,
                b->rl.ch_step);
    }
}

/* The line ended during the run: say how (QEMU's exit status if it has one). */
static void report_line_closed(bridge_t *b)
{
    char how[80] = "closed the serial line";
    if (b->image) {
        for (int i = 0; i < 100 && !qemu_exited(b); i++) {
            struct timespec ts = {0, 10 * 1000 * 1000};
            nanosleep(&ts, NULL);
        }
        if (b->qemu_pid < 0) { describe_status(b->qemu_status, how, sizeof how); }
    }
    fprintf(stderr, "%s: robot %u: %s %s during the run\n", b->prog, b->config.robot_id,
            b->image ? b->qemu : b->device, how);
}

/* Steps from LCM to the line, answers back, serial re-sends of the step in
 * flight, until the run ends; the exit status. */
static int bridge_serve(bridge_t *b)
{
    int lcm_fd = lcm_get_fileno(b->rl.lcm[PROC_BUS_STEP]);
    while (!proc_stop_requested && !b->rl.fatal) {
        double now = proc_now();
        robot_lcm_hello_if_due(&b->rl, now);
        if (b->inflight_seq != 0 && now - b->inflight_sent >= b->resend_s) {
            b->serial_resends++;
            b->inflight_sent = now;
            send_msg(b, b->inflight_msg, APQ_WIRE_STEP_LEN);
        }
        int wait_ms = 100;
        if (b->inflight_seq != 0) {
            double left = b->inflight_sent + b->resend_s - now;
            wait_ms = left <= 0 ? 0 : (int)(left * 1000.0) + 1;
            if (wait_ms > 100) { wait_ms = 100; }
        }
        struct pollfd p[3] = {{.fd = lcm_fd, .events = POLLIN}, {.fd = b->fd, .events = POLLIN},
                              {.fd = b->qemu_err_fd, .events = POLLIN}};
        int rc = poll(p, b->qemu_err_fd >= 0 ? 3 : 2, wait_ms);
        if (rc < 0 && errno == EINTR) { continue; }
        if (rc < 0) {
            fprintf(stderr, "%s: poll: %s\n", b->prog, strerror(errno));
            return 1;
        }
        if (p[2].revents & (POLLIN | POLLHUP)) { qemu_forward_stderr(b); }
        if ((p[1].revents & (POLLIN | POLLHUP | POLLERR)) && read_line(b, on_payload) != 0) {
            report_line_closed(b);
            return 1;
        }
        if (p[0].revents & POLLIN) {
            if (robot_lcm_handle(&b->rl, -1) != 0) {
                fprintf(stderr, "%s: robot %u: LCM receive failed\n", b->prog, b->config.robot_id);
                return 1;
            }
            on_steps(b);
        }
        int end = robot_lcm_check_end(&b->rl, proc_now(), b->idle_timeout);
        if (end >= 0) { return end; }
    }
    return 0;
}

/* The run's account on stderr: the image's (from its REPORT) and the line's. */
static void bridge_print_account(const bridge_t *b)
{
    const apq_frame_stats_t *s = &b->dec.stats;
    const unsigned id = b->config.robot_id;
    if (b->have_report) {
        const apq_wire_report_t *r = &b->report;
        const apq_wire_counters_t *w = &r->wire;
        fprintf(stderr, "robot %u: %s%" PRIu64 " steps answered, %" PRIu64 " re-sends, %" PRIu64 " updates, "
                        "Q checksum %08x, %s store %" PRIu32 "/%" PRIu32 " states, %" PRIu64 " updates skipped\n",
                id, proc_stop_requested ? "stopped by a signal; " : "", r->steps_answered, r->duplicates, r->updates,
                (unsigned)r->q_checksum, r->store == APQ_WIRE_STORE_SPARSE ? "sparse" : r->store == APQ_WIRE_STORE_VALUES ? "values" : "dense", r->store_used,
                r->store_capacity, r->skipped_updates);
        fprintf(stderr, "robot %u: serial: image received %" PRIu32 " frames, dropped %" PRIu32
                        " (crc %" PRIu32 ", cobs %" PRIu32 ", runt %" PRIu32 ", oversize %" PRIu32 ", type %" PRIu32
                        ", length %" PRIu32 ", overrun %" PRIu32 ", before config %" PRIu32 "), %" PRIu32
                        " bytes before the first delimiter\n",
                id, w->frames_ok, w->bad_crc + w->bad_cobs + w->runt + w->oversize + w->bad_type + w->bad_len +
                w->unconfigured, w->bad_crc, w->bad_cobs, w->runt, w->oversize, w->bad_type, w->bad_len,
                w->uart_overrun, w->unconfigured, w->unsynced);
        fprintf(stderr, "robot %u: serial: image %s, accepted %" PRIu32 " signed frames, dropped %" PRIu32
                        " unsigned, %" PRIu32 " bad MAC, %" PRIu32 " unknown sender, %" PRIu32 " replayed, %" PRIu32
                        " without a key\n",
                id, w->keyed ? "keyed" : "unkeyed", w->sig_accepted, w->sig_unsigned, w->sig_bad_mac,
                w->sig_unknown_sender, w->sig_replayed, w->sig_no_key);
    }
    const apq_sig_rx_t *g = &b->sig_rx.sig;
    fprintf(stderr, "robot %u: serial: bridge %s, accepted %" PRIu32 " signed frames, dropped %" PRIu32
                    " unsigned, %" PRIu32 " bad MAC, %" PRIu32 " unknown sender, %" PRIu32 " replayed, %" PRIu32
                    " without a key\n",
            id, b->keyed ? "keyed" : "unkeyed", g->accepted, g->dropped[APQ_SIG_UNSIGNED], g->dropped[APQ_SIG_BAD_MAC],
            g->dropped[APQ_SIG_UNKNOWN_SENDER], g->dropped[APQ_SIG_REPLAYED], b->sig_rx.no_key);
    fprintf(stderr, "robot %u: serial: bridge sent %" PRIu64 " frames (%" PRIu64 " serial re-sends, %" PRIu64
                    " simulator re-sends absorbed), received %" PRIu32 ", dropped %" PRIu64
                    " (crc %" PRIu32 ", cobs %" PRIu32 ", runt %" PRIu32 ", oversize %" PRIu32 ", type %" PRIu64
                    ", length %" PRIu64 "), %" PRIu32 " bytes before the first delimiter; line faults to the image: %" PRIu64 " dropped, %" PRIu64
                    " corrupted, %" PRIu64 " inserted; from it: %" PRIu64 ", %" PRIu64 ", %" PRIu64 "\n",
            id, b->frames_sent, b->serial_resends, b->sim_resends_absorbed, s->ok,
            (uint64_t)apq_frame_dropped(s) + b->bad_type + b->bad_len, s->bad_crc, s->bad_cobs, s->runt,
            s->oversize, b->bad_type, b->bad_len, s->unsynced, b->wire_tx.dropped, b->wire_tx.corrupted, b->wire_tx.inserted,
            b->wire_rx.dropped, b->wire_rx.corrupted, b->wire_rx.inserted);
}

/* The whole run on the line: open it, configure the image, serve the run;
 * the exit status. */
static int bridge_run(bridge_t *b)
{
    b->fd = b->image ? start_qemu(b, b->qemu_path, b->image) : open_device(b, b->device, b->baud);
    if (b->fd < 0) { return b->image ? 1 : 2; } /* a --device that is none is a bad option */
    int exit_code = configure(b, b->boot_timeout);
    if (exit_code != 0 || proc_stop_requested) { return exit_code; }
    bridge_join(b);
    exit_code = bridge_serve(b);
    if (b->rl.fatal) { exit_code = b->rl.fatal; }
    if (b->rl.refused_rom) { robot_lcm_farewell(&b->rl); }
    if (!b->quiet) { bridge_print_account(b); }
    return exit_code;
}

int main(int argc, char **argv)
{
    static bridge_t b;
    proc_values_t v;
    proc_buses_t buses;
    int rc = bridge_setup(&b, &v, &buses, argc, argv);
    if (rc != BRIDGE_GO_ON) { return rc; }
    signal(SIGPIPE, SIG_IGN); /* a closed line is an error return, not a silent death */
    proc_install_stop_signals();
    if (robot_lcm_open(&b.rl, &buses, v.v[PP_PREFIX].text, b.prog) != 0) { return 2; } /* a bad URL */
    rc = bridge_run(&b);
    if (b.fd >= 0) { close(b.fd); }
    stop_qemu(&b);
    robot_lcm_close(&b.rl);
    return rc;
}
