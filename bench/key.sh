# bench/key.sh - sourced by the benchmark's scripts: KEY_ARGS, the options
# that give every process the benchmark's run key (proc/proc_key.h), a file
# of 32 random bytes made once with mode 0600: build/bench/run.key (a
# benchmark's key, never a real run's; make sim-run makes those).
bench_key_file=build/bench/run.key
if [ ! -f "$bench_key_file" ]; then
    mkdir -p build/bench
    (umask 077 && head -c 32 /dev/urandom > "$bench_key_file.tmp" && mv "$bench_key_file.tmp" "$bench_key_file")
fi
KEY_ARGS=(--key-file "$bench_key_file")
