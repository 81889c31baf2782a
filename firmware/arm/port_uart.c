/* port_uart.c - the robot's transport over a serial line (port.h).
 *
 * Bytes from the UART ring (uart_stm32.c) go through the frame decoder
 * (apq_frame.c) and the message codec (apq_wire.c). A CONFIG is answered
 * with an ACK; STEPs go to the robot loop (firmware/robot_fw.c); its answers go back
 * as ACTION frames, and the answer to a SHUTDOWN step as a REPORT (with the
 * Q store's account, dense or sparse, as a host robot's report). Every
 * frame or message that is not right is dropped and counted; the lockstep
 * re-sends what was lost. All state is static and fixed in size.
 *
 * Signing (apq_wire.h, version 5): a KEY before the CONFIG gives the image
 * the run's key and a counter base; from then on it takes only frames the
 * bridge (APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_BRIDGE)) signed with a counter
 * above the last, and signs each frame it sends as its robot id with the
 * next counter above the base. The key is fixed with the configuration: a
 * later KEY with another key is refused (counted as no_key). */
#include "port.h"

#include "apq_frame.h"
#include "apq_wire.h"
#include "uart_stm32.h"

static apq_frame_dec_t rx;
static apq_wire_counters_t counts;
static apq_wire_rx_t sig_rx;  /* the signature check of what arrives */
static apq_sig_tx_t sig_tx;   /* the signer of what goes out (when sig_rx.keyed) */
static apq_wire_key_t run_key; /* the KEY taken (a re-sent one is the same) */
static int configured;        /* a good CONFIG was taken: the key is fixed */
static apq_wire_config_t config;
static int uart_up;
static int agent_ready; /* the ACK is out: a repeated CONFIG gets it again */
/* Q checksums are a pass over every joint state (0.1 s on 23x23 under QEMU,
 * seconds on 63x63), and the ring fills with the bridge's re-sends meanwhile:
 * each is taken once. The ACK's is of the table after apq_init, also when a
 * re-sent CONFIG is answered later; a re-sent SHUTDOWN step (the same seq) is
 * answered without learning, so its REPORT has the first one's checksum. */
static uint32_t init_checksum;
static int64_t report_seq;
static uint32_t report_checksum;
static int have_report;

static void up(void)
{
    if (!uart_up) {
        uart_init();
        apq_frame_dec_init(&rx);
        apq_wire_rx_init(&sig_rx);
        uart_up = 1;
    }
}

/* payload has room for the trailer (APQ_WIRE_SIG_BYTES after len). */
static void send_payload(uint8_t *payload, size_t len)
{
    len = apq_wire_seal(sig_rx.keyed ? &sig_tx : NULL, payload, len);
    static uint8_t wire[APQ_FRAME_MAX_WIRE]; /* static: the REPORT's path stays within -Wstack-usage */
    size_t n = apq_frame_encode(payload, len, wire, sizeof wire);
    uart_write(wire, n);
}

static apq_params_t params_of(const apq_wire_config_t *c)
{
    return (apq_params_t){.alpha0 = c->alpha0_q16, .alpha_decay_trials = c->alpha_decay_trials,
                          .epsilon0 = c->epsilon0_q16, .epsilon_decay_trials = c->epsilon_decay_trials,
                          .sample_len = c->sample_len, .informed = c->informed};
}

static void send_ack(uint8_t status, const apq_wire_config_t *c, uint32_t q_checksum)
{
    apq_wire_ack_t ack = {.status = status, .history_len = APQ_HISTORY_LEN, .map_width = APQ_MAP_WIDTH,
                          .map_height = APQ_MAP_HEIGHT, .map_hash = APQ_MAP_HASH, .gamma_q16 = APQ_GAMMA_Q16,
                          .success_q16 = APQ_SUCCESS_Q16, .reward_step_q16 = APQ_REWARD_STEP_Q16,
                          .agent_bytes = (uint32_t)sizeof(apq_agent_t), .config = *c,
                          .q_checksum = q_checksum, .q_bits = APQ_Q_BITS, .num_robots = APQ_NUM_ROBOTS};
    uint8_t buf[APQ_WIRE_ACK_LEN + APQ_WIRE_SIG_BYTES];
    send_payload(buf, apq_wire_encode_ack(buf, &ack));
}

static uint8_t check_config(const apq_wire_config_t *c)
{
    if (c->version != APQ_WIRE_VERSION) { return APQ_WIRE_ERR_VERSION; }
    apq_params_t p = params_of(c);
    if (c->robot_id >= APQ_NUM_ROBOTS || apq_params_check(&p) != APQ_OK) { return APQ_WIRE_ERR_PARAMS; }
    return APQ_WIRE_OK;
}

/* A CONFIG after the first: the bridge re-sends it until it hears an ACK,
 * so the same one is acknowledged again; another one is refused. */
static int same_config(const apq_wire_config_t *a, const apq_wire_config_t *b)
{
    return a->version == b->version && a->robot_id == b->robot_id && a->informed == b->informed &&
           a->sample_len == b->sample_len && a->alpha0_q16 == b->alpha0_q16 &&
           a->alpha_decay_trials == b->alpha_decay_trials && a->epsilon0_q16 == b->epsilon0_q16 &&
           a->epsilon_decay_trials == b->epsilon_decay_trials && a->run_seed == b->run_seed;
}

static void on_late_config(const apq_wire_config_t *c)
{
    if (same_config(c, &config)) {
        send_ack(APQ_WIRE_OK, &config, agent_ready ? init_checksum : 0);
    } else {
        send_ack(APQ_WIRE_ERR_BUSY, c, 0);
    }
}

static int same_key(const apq_wire_key_t *a, const apq_wire_key_t *b)
{
    uint8_t diff = 0;
    for (int i = 0; i < APQ_SIG_KEY_BYTES; i++) { diff |= (uint8_t)(a->key.bytes[i] ^ b->key.bytes[i]); }
    return diff == 0 && a->counter_base == b->counter_base;
}

/* A KEY: taken until the configuration (the bridge re-sends it with each
 * CONFIG; the same one again changes nothing), refused after it. */
static void on_key(const uint8_t *p, size_t n)
{
    apq_wire_key_t k;
    if (apq_wire_decode_key(p, n, &k) != 0) { return; }
    if (sig_rx.keyed && same_key(&k, &run_key)) { return; }
    if (configured) {
        sig_rx.no_key++;
        return;
    }
    run_key = k;
    /* (re)keyed: the bridge's last counter becomes the base; the counts stay */
    apq_wire_rx_key(&sig_rx, &k.key, APQ_SIG_SENDER_BIT(APQ_SIG_SENDER_BRIDGE), k.counter_base);
    apq_sig_tx_init(&sig_tx, &k.key, 0, k.counter_base); /* the sender id: the CONFIG's robot id */
}

/* The next good message (its length, the trailer cut off; its type in
 * *type), 0 when the ring holds no whole frame. KEYs are handled here. */
static size_t next_payload(const uint8_t **payload, int *type)
{
    int b;
    while ((b = uart_getc()) >= 0) {
        size_t n = apq_frame_dec_push(&rx, (uint8_t)b, payload);
        if (n == 0) { continue; }
        size_t len = 0;
        int t = apq_wire_rx_open(&sig_rx, *payload, n, &len);
        if (t == APQ_WIRE_RX_BAD_TYPE) { counts.bad_type++; continue; }
        if (t == APQ_WIRE_RX_BAD_LEN) { counts.bad_len++; continue; }
        if (t < 0) { continue; } /* signature or no key: counted in sig_rx */
        if (t == APQ_WIRE_KEY) {
            on_key(*payload, len);
            continue;
        }
        *type = t;
        return len;
    }
    return 0;
}

int port_get_config(uint8_t *robot_id, apq_params_t *params, uint64_t *run_seed)
{
    up();
    const uint8_t *p;
    size_t n;
    int type;
    while ((n = next_payload(&p, &type)) != 0) {
        apq_wire_config_t c;
        if (apq_wire_decode_config(p, n, &c) != 0) {
            if (type == APQ_WIRE_STEP) { counts.unconfigured++; } else { counts.bad_type++; }
            continue;
        }
        config = c;
        sig_tx.sender = c.robot_id; /* the bridge takes this robot's frames only */
        uint8_t status = check_config(&config);
        if (status != APQ_WIRE_OK) {
            send_ack(status, &config, 0);
            continue;
        }
        configured = 1;
        *robot_id = config.robot_id;
        *params = params_of(&config);
        *run_seed = config.run_seed;
        /* The ACK goes out from port_agent_ready, once the agent exists. */
        return 0;
    }
    return -1;
}

int port_agent_ready(apq_agent_t *agent, apq_link_t *link)
{
    (void)link;
    agent_ready = 1;
    init_checksum = apq_q_checksum(agent);
    send_ack(APQ_WIRE_OK, &config, init_checksum);
    return PORT_RUN;
}

int port_recv_step(int64_t *seq, apq_obs_t *obs)
{
    const uint8_t *p;
    size_t n;
    int type;
    while ((n = next_payload(&p, &type)) != 0) {
        if (apq_wire_decode_step(p, n, seq, obs) == 0) { return 1; }
        apq_wire_config_t c;
        if (apq_wire_decode_config(p, n, &c) == 0) {
            on_late_config(&c);
        } else {
            counts.bad_type++; /* an ACK, ACTION or REPORT: only the robot sends those */
        }
    }
    return 0;
}

void port_send_action(int64_t seq, uint8_t action)
{
    uint8_t buf[APQ_WIRE_ACTION_LEN + APQ_WIRE_SIG_BYTES];
    send_payload(buf, apq_wire_encode_action(buf, seq, action));
}

void port_send_report(int64_t seq, const apq_agent_t *agent, const apq_link_t *link)
{
    counts.frames_ok = rx.stats.ok;
    counts.bad_crc = rx.stats.bad_crc;
    counts.bad_cobs = rx.stats.bad_cobs;
    counts.runt = rx.stats.runt;
    counts.oversize = rx.stats.oversize;
    counts.unsynced = rx.stats.unsynced;
    counts.uart_overrun = uart_overruns();
    apq_wire_rx_counts(&sig_rx, &counts);
    if (!have_report || seq != report_seq) {
        report_checksum = apq_q_checksum(agent);
        report_seq = seq;
        have_report = 1;
    }
    apq_store_stats_t ss;
    apq_store_stats(agent, &ss);
    apq_wire_report_t m = {.seq = seq, .q_checksum = report_checksum, .updates = agent->updates,
                           .steps_answered = link->answered, .duplicates = link->duplicates,
                           .dropped_stale = link->dropped_stale, .dropped_invalid = link->dropped_invalid,
                           .wire = counts,
                           .store = ss.kind == APQ_STORE_SPARSE   ? APQ_WIRE_STORE_SPARSE
                                    : ss.kind == APQ_STORE_VALUES ? APQ_WIRE_STORE_VALUES
                                                                  : APQ_WIRE_STORE_DENSE,
                           .store_capacity = ss.capacity, .store_used = ss.used,
                           .skipped_updates = ss.skipped_updates, .agent_bytes = (uint32_t)sizeof(apq_agent_t),
                           .value_capacity = ss.value_capacity, .values_used = ss.values_used};
    uint8_t buf[APQ_WIRE_REPORT_LEN + APQ_WIRE_SIG_BYTES];
    send_payload(buf, apq_wire_encode_report(buf, &m));
}

int port_wait(void)
{
    uart_wait();
    return PORT_RUN;
}
