/* test_bus.c - the run's three LCM buses from its one URL (proc_buses_derive,
 * proc/proc_util.c): a udpm URL's ports P, P+1, P+2 with its group
 * and options kept, other providers on their one URL, the overrides, and
 * the URLs it refuses. host_tools/apq_tools/buses.py derives the same
 * (tests/python/test_buses.py holds it to these cases). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <cmocka.h>

#include "proc_util.h"

static void derive_ok(const char *base, const char *const override[PROC_NUM_BUSES], const char *step,
                      const char *answer, const char *records)
{
    proc_buses_t b;
    char why[600];
    assert_int_equal(proc_buses_derive(base, override, &b, why, sizeof why), 0);
    assert_string_equal(b.url[PROC_BUS_STEP], step);
    assert_string_equal(b.url[PROC_BUS_ANSWER], answer);
    assert_string_equal(b.url[PROC_BUS_RECORDS], records);
}

static void derive_fails(const char *base, const char *words)
{
    proc_buses_t b;
    char why[600];
    assert_int_equal(proc_buses_derive(base, NULL, &b, why, sizeof why), -1);
    assert_non_null(strstr(why, words));
}

static void test_udpm_url_gives_three_consecutive_ports(void **state)
{
    (void)state;
    derive_ok("udpm://239.255.76.67:7667?ttl=0", NULL, "udpm://239.255.76.67:7667?ttl=0",
              "udpm://239.255.76.67:7668?ttl=0", "udpm://239.255.76.67:7669?ttl=0");
    /* every option is kept, on every bus */
    derive_ok("udpm://239.1.2.3:9000?ttl=1&recv_buf_size=2097152", NULL,
              "udpm://239.1.2.3:9000?ttl=1&recv_buf_size=2097152", "udpm://239.1.2.3:9001?ttl=1&recv_buf_size=2097152",
              "udpm://239.1.2.3:9002?ttl=1&recv_buf_size=2097152");
    derive_ok("udpm://239.1.2.3:65533", NULL, "udpm://239.1.2.3:65533", "udpm://239.1.2.3:65534",
              "udpm://239.1.2.3:65535");
    /* an empty address is LCM's default group and port */
    derive_ok("udpm://?ttl=0", NULL, "udpm://239.255.76.67:7667?ttl=0", "udpm://239.255.76.67:7668?ttl=0",
              "udpm://239.255.76.67:7669?ttl=0");
}

static void test_other_providers_carry_every_bus(void **state)
{
    (void)state;
    derive_ok("memq://", NULL, "memq://", "memq://", "memq://");
    derive_ok("tcpq://localhost:7700", NULL, "tcpq://localhost:7700", "tcpq://localhost:7700",
              "tcpq://localhost:7700");
}

static void test_overrides_replace_their_bus_only(void **state)
{
    (void)state;
    const char *const records_only[PROC_NUM_BUSES] = {NULL, "", "udpm://239.9.9.9:5000?ttl=1"};
    derive_ok("udpm://239.255.76.67:7667?ttl=0", records_only, "udpm://239.255.76.67:7667?ttl=0",
              "udpm://239.255.76.67:7668?ttl=0", "udpm://239.9.9.9:5000?ttl=1");
    const char *const all[PROC_NUM_BUSES] = {"udpm://239.0.0.1:1?ttl=1", "udpm://239.0.0.2:1?ttl=1",
                                             "udpm://239.0.0.3:1?ttl=1"};
    /* with every bus given, the base URL need not be derivable */
    derive_ok("udpm://239.255.76.67", all, all[0], all[1], all[2]);
}

static void test_underivable_udpm_urls_are_refused(void **state)
{
    (void)state;
    derive_fails("udpm://239.255.76.67", "names no port");
    derive_fails("udpm://239.255.76.67?ttl=0", "names no port");
    derive_fails("udpm://239.255.76.67:65534?ttl=0", "P in 1..65533");
    derive_fails("udpm://239.255.76.67:0", "P in 1..65533");
    derive_fails("udpm://239.255.76.67:x7667", "port 'x7667'");
    derive_fails("udpm://239.255.76.67:7667x", "port '7667x'");
    char long_url[PROC_URL_MAX + 10];
    memset(long_url, 'a', sizeof long_url - 1);
    long_url[sizeof long_url - 1] = '\0';
    memcpy(long_url, "udpm://", 7);
    derive_fails(long_url, "longer than");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_udpm_url_gives_three_consecutive_ports),
        cmocka_unit_test(test_other_providers_carry_every_bus),
        cmocka_unit_test(test_overrides_replace_their_bus_only),
        cmocka_unit_test(test_underivable_udpm_urls_are_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
