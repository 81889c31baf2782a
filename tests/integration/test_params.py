"""The parameter table (proc/proc_params.c, exported as
build/apq_params.json) against the real programs, and the refusal of a world
a ROM was not built for: by the robots and by the simulator over real LCM
(ports 7951-7953, one per test), and by the batch runner."""
import json
import re
import subprocess

import lcm
import pytest

from harness import KEY_ARGS, REPO, ROM_5X5, SIM, FakeSimulator, apq, batch_bin, bus_url, lcm_url, reaped, robot_bin, wait_all

PARAMS = json.loads((REPO / "build" / "apq_params.json").read_text())["params"]
ROMGEN = REPO / "build" / "bin" / "apq_romgen"
BRIDGE = REPO / "build" / "bin" / "apq_bridge"
PROGRAMS = {"apq_sim": SIM, "apq_robot": robot_bin("5x5"), "apq_batch": batch_bin("5x5"), "apq_romgen": ROMGEN,
            "apq_bridge": BRIDGE}
PORT = 7951


def sample_value(p):
    """A valid value of an entry, as a command-line word."""
    if p["default"] is not None and p["type"] != "flag":
        return str(p["default"])
    if p["type"] == "choice":
        return p["choices"][0]
    return {"real": str(p["max"]), "int": str(p["min"]), "u64": "1", "seeds": "1", "text": "x"}.get(p["type"])


@pytest.mark.parametrize("program", sorted(PROGRAMS))
def test_every_program_takes_exactly_the_options_the_table_gives_it(program):
    """Each option of the program's scope is accepted (a valid value, then --help: exit 0) and
    documented; --help documents no other; an option of the table that the program does not
    take is refused (exit 2)."""
    binary = str(PROGRAMS[program])
    help_text = subprocess.run([binary, "--help"], capture_output=True, text=True, check=True).stdout
    mine = [p for p in PARAMS if program in p["scopes"]]
    assert mine
    documented = set(re.findall(r"^  --([a-z0-9-]+)", help_text, re.M))
    assert documented == {p["name"] for p in mine} | {"help"}, program
    for p in mine:
        assert re.search(rf"--{re.escape(p['name'])}\b", help_text), (program, p["name"])
        value = [] if p["type"] == "flag" else [sample_value(p)]
        r = subprocess.run([binary, f"--{p['name']}", *value, "--help"], capture_output=True, text=True)
        assert r.returncode == 0, (program, p["name"], r.stderr)
    names = {p["name"] for p in mine}
    for p in PARAMS:
        # getopt_long takes an unambiguous abbreviation: --seed is apq_batch's --seeds
        if not any(n.startswith(p["name"]) for n in names):
            value = [] if p["type"] == "flag" else [sample_value(p)]
            r = subprocess.run([binary, f"--{p['name']}", *value, "--help"], capture_output=True, text=True)
            assert r.returncode == 2, (program, p["name"])


def test_out_of_range_values_name_the_option_and_the_range():
    r = subprocess.run([str(robot_bin("5x5")), *KEY_ARGS, "--id", "0", "--epsilon0", "1.5"], capture_output=True, text=True)
    assert r.returncode == 2 and "--epsilon0 1.5 is out of range [0, 1]" in r.stderr
    r = subprocess.run([str(ROMGEN), "--map", str(REPO / "maps/5x5.map"), "--out", "/nonexistent",
                        "--success", "1.5"], capture_output=True, text=True)
    assert r.returncode == 2 and "--success 1.5 is out of range [1e-06, 1]" in r.stderr
    r = subprocess.run([str(ROMGEN), "--out", "/nonexistent"], capture_output=True, text=True)
    assert r.returncode == 2 and "--map FILE is required" in r.stderr


def test_make_takes_its_defaults_from_the_table():
    mk = (REPO / "build" / "apq_params.mk").read_text()
    for p in PARAMS:
        if p["make_var"]:
            default = p["default"]
            assert f"\n{p['make_var']} ?= {default}\n" in mk, p["make_var"]
    out = subprocess.run(["make", "-s", "--no-print-directory", "help"], cwd=REPO, capture_output=True, text=True,
                         check=True).stdout
    assert "ALPHA0=0.5" in out and "REWARD_STEP=-0.04" in out and "MAP=5x5" in out


def start_robot(port):
    return subprocess.Popen([str(robot_bin("5x5")), *KEY_ARGS, "--id", "0", "--lcm-url", lcm_url(port), "--idle-timeout", "20"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("world,words", [
    ((62259, 52429, -2621), ["success 0.9 (Q16 58982)", "success 0.8 (Q16 52429)", "make SUCCESS=0.8"]),
    ((62259, 58982, -3277), ["reward_step -0.04 (Q16 -2621)", "reward_step -0.05 (Q16 -3277)",
                             "make REWARD_STEP=-0.05"]),
    ((64881, 58982, -2621), ["gamma 0.95 (Q16 62259)", "gamma 0.99 (Q16 64881)", "--gamma 0.95"]),
])
def test_robot_refuses_a_world_its_rom_was_not_built_for(world, words):
    fake = FakeSimulator(PORT, world)
    robot = start_robot(PORT)
    try:
        fake.drive(robot, until=lambda f: False)
        _, err = robot.communicate(timeout=10)
    finally:
        if robot.poll() is None:
            robot.kill()
            robot.wait()
    assert robot.returncode == 2, err
    for w in words:
        assert w in err, (w, err)
    assert not any(a.seq == 1 for a in fake.actions)  # nothing answered, nothing learned
    hellos = [a for a in fake.actions if a.seq == 0]
    assert hellos, "the robot tells the simulator why it leaves"
    assert all((h.rom_gamma_q16, h.rom_success_q16, h.rom_reward_step_q16) == ROM_5X5 for h in hellos)


@pytest.mark.parametrize("world", [ROM_5X5, (0, 0, 0)], ids=["same world", "world not stated"])
def test_robot_answers_a_world_its_rom_was_built_for(world):
    fake = FakeSimulator(PORT + 1, world)
    robot = start_robot(PORT + 1)
    try:
        fake.drive(robot, until=lambda f: any(a.seq == 1 for a in f.actions))
        robot.terminate()
        _, err = robot.communicate(timeout=10)
    finally:
        if robot.poll() is None:
            robot.kill()
            robot.wait()
    answers = [a for a in fake.actions if a.seq == 1]
    assert answers, err
    assert (answers[0].rom_gamma_q16, answers[0].rom_success_q16, answers[0].rom_reward_step_q16) == ROM_5X5
    assert robot.returncode == 0, err


@pytest.mark.parametrize("count", [3, 0])
def test_robot_refuses_a_run_of_another_robot_count(count):
    """A step of the robot's map (its hash) but another robot count (step_t.num_robots): the robot's
    learner is built for its map's count, so it refuses the run, naming both counts (exit 2)."""
    fake = FakeSimulator(7945, ROM_5X5)
    fake.step.num_robots = count
    robot = start_robot(7945)
    try:
        fake.drive(robot, until=lambda f: False)
        _, err = robot.communicate(timeout=10)
    finally:
        if robot.poll() is None:
            robot.kill()
            robot.wait()
    assert robot.returncode == 2, err
    assert f"the simulator runs {count} robots; this robot can join runs of 2" in err, err
    assert not any(a.seq == 1 for a in fake.actions)  # nothing answered, nothing learned


def test_a_robot_id_beyond_its_maps_robots_is_refused():
    r = subprocess.run([str(robot_bin("5x5")), *KEY_ARGS, "--id", "2"], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "has 2 robots (ids 0..1)" in r.stderr, r.stderr
    r = subprocess.run([str(robot_bin("5x5")), *KEY_ARGS, "--id", "4"], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "--id" in r.stderr, r.stderr


def test_batch_runner_takes_every_world_option_of_the_simulator():
    def world(program):
        return {p["name"] for p in PARAMS if program in p["scopes"] and not p["process"]}
    assert world("apq_sim") - world("apq_batch") == {"seed"}  # apq_batch: --seeds A[-B]
    assert {"gamma", "success", "reward-step", "reward-collision", "mistime", "footprint"} <= world("apq_batch")


@pytest.mark.parametrize("args,words", [
    (["--success", "0.8"], ["success 0.9 (Q16 58982)", "success 0.8 (Q16 52429)", "make SUCCESS=0.8"]),
    (["--gamma", "0.99"], ["gamma 0.95 (Q16 62259)", "gamma 0.99 (Q16 64881)", "--gamma 0.95"]),
    (["--reward-step", "-0.05"], ["reward_step -0.04 (Q16 -2621)", "reward_step -0.05 (Q16 -3277)"]),
])
def test_batch_runner_refuses_a_world_its_rom_was_not_built_for(args, words, tmp_path):
    r = subprocess.run([str(batch_bin("5x5")), "--map", str(REPO / "maps/5x5.map"), "--trials", "10", "--jobs", "1",
                        "--out", str(tmp_path / "out"), *args], capture_output=True, text=True)
    assert r.returncode == 2 and not r.stdout, (args, r.stderr)
    for w in words:
        assert w in r.stderr, (w, r.stderr)
    assert not (tmp_path / "out").exists()  # refused before anything ran or was written


def test_batch_runner_runs_the_world_its_rom_was_built_for():
    r = subprocess.run([str(batch_bin("5x5")), "--map", str(REPO / "maps/5x5.map"), "--trials", "10", "--jobs", "1",
                        "--gamma", "0.95", "--success", "0.9", "--reward-step", "-0.04", "--reward-collision", "-0.2"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split()[:2] == ["1", "10"]


def test_simulator_and_robots_refuse_each_other_when_the_rom_was_built_for_another_world():
    """apq_sim told success 0.8, robots built for 0.9: each side names both values; the
    simulator ends the run (ABORTED run_t, aborted summary_t, SHUTDOWN) with exit 2."""
    from harness import Listener, start_robots, wait_for_hellos
    port = PORT + 2
    summaries = []
    lc = lcm.LCM(bus_url(port, "records"))
    lc.subscribe("APQ_SUMMARY", lambda ch, data: summaries.append(apq.summary_t.decode(data)))
    listener = Listener(port)
    robots = start_robots(port)
    wait_for_hellos(port, robots)  # both listen: each hears the world it refuses
    sim = subprocess.Popen([str(SIM), *KEY_ARGS, "--map", str(REPO / "maps/5x5.map"), "--trials", "10", "--success", "0.8",
                            "--lcm-url", lcm_url(port), "--progress", "0"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    with reaped(sim, robots):
        sim_err, robot_errs = wait_all(sim, robots, 60, 40)
    rec = listener.close()
    while lc.handle_timeout(100) > 0:  # what the socket kept while the processes ran
        pass
    assert sim.returncode == 2, sim_err
    assert "success 0.9 (Q16 58982)" in sim_err and "success 0.8 (Q16 52429)" in sim_err, sim_err
    assert [p.returncode for p in robots] == [2, 2], robot_errs
    assert all("success 0.8 (Q16 52429)" in e for e in robot_errs), robot_errs
    aborted = [r for r in rec.runs if r.status == apq.run_t.STATUS_ABORTED]
    assert aborted and "success 0.8 (Q16 52429)" in aborted[0].message
    assert not rec.trials  # nothing was learned
    docs = [json.loads(m.json) for m in summaries]
    assert docs and docs[-1]["status"] == "aborted", docs
    assert "success 0.8 (Q16 52429)" in docs[-1]["message"], docs[-1]


def test_the_bridge_takes_every_option_sim_run_hands_a_robot():
    """sim-run starts a QEMU robot as the bridge with the robot's command line (qemu_robot.py)."""
    def takes(program):
        return {p["name"] for p in PARAMS if program in p["scopes"]}
    from_sim_run = {p["name"] for p in PARAMS if "sim-run" in p["scopes"] and "apq_robot" in p["scopes"]}
    assert from_sim_run <= takes("apq_bridge")
    assert {"id", "init", "run-id", "lcm-url", "prefix"} <= takes("apq_bridge")


@pytest.mark.parametrize("program", ["apq_sim", "apq_robot", "apq_bridge"])
def test_a_bus_url_without_room_for_three_buses_is_refused(program):
    # --lcm-url udpm://G:P gives the buses P, P+1, P+2: a P above 65533 (or an
    # override that is not a URL) is refused before any socket is opened.
    extra = {"apq_sim": ["--map", "maps/5x5.map"], "apq_robot": ["--id", "0"],
             "apq_bridge": ["--id", "0", "--image", "build/no-such-image.elf"]}[program]
    for url, words in (("udpm://239.255.76.67:65534?ttl=0", "has port '65534': the buses need ports P, P+1, P+2"),
                       ("udpm://239.255.76.67?ttl=0", "names no port")):
        r = subprocess.run([str(PROGRAMS[program]), *KEY_ARGS, *extra, "--lcm-url", url], cwd=REPO, capture_output=True,
                           text=True, timeout=10)
        assert r.returncode == 2, (program, url, r.stderr)
        assert r.stderr.startswith(f"{PROGRAMS[program]}: the udpm URL '{url}' {words}"), r.stderr
