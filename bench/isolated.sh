#!/bin/bash
# bench/isolated.sh COMMAND...: run COMMAND in a private network namespace
# whose loopback carries multicast, so that a benchmark's (or a test's) LCM
# traffic neither meets nor is slowed by other runs on this machine. Needs
# unprivileged user namespaces (unshare -r) and iproute2.
#   bench/isolated.sh bench/resend.sh 7711
if [ $# -eq 0 ] || [ "$1" = "--help" ] || [ "$1" = "-h" ]; then
    sed -n '2,6p' "$0" | sed 's/^# \{0,1\}//'
    [ $# -eq 0 ] && exit 2 || exit 0
fi
exec unshare -rn bash -c 'ip link set lo up && ip link set lo multicast on &&
    ip route add 224.0.0.0/4 dev lo && exec "$@"' _ "$@"
