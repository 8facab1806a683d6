"""The compose stack in real containers: deploy/compose.yaml run with podman.

1. Images: `scripts/containers.sh tools base build-host stand-ins` installs
   podman (runc) and mmdebstrap when missing, makes the bookworm base image
   when missing, builds the four service images from the runtime stage of
   docker/*.Dockerfile with this build's binaries (tag GRACE_IMAGE_TAG,
   default "ctest"), and Redis and Prometheus from Debian's packages
   (tests/containers/*.Dockerfile: no registry is reachable here).
2. The stack: deploy/compose.yaml plus an override generated here (host
   network, every address on 127.0.0.1 with free ports, the stand-in images,
   a Prometheus config that is deploy/prometheus/prometheus.yml with those
   addresses and a 1 s scrape interval), started by compose_stack.py.
   Grafana is not started (no Debian package, no registry).
3. Checks: every service's image HEALTHCHECK (`grace health`) and Redis'
   healthcheck pass; the four services run as uid/gid 10001 with no
   capabilities, no-new-privileges and a read-only root file system; `grace
   batch` scores the twin through the orchestrator container, with the llm's
   answers in the stack's Redis; Prometheus in the stack scrapes all four
   services and sees the batch; SIGTERM to the stack (podman stop, service by
   service, the orchestrator first) drains: every service exits 0 within its
   stop_grace_period after logging the drain, and each scene of a batch in
   flight during the stop is either answered or refused with UNAVAILABLE
   (up to one round of calls at the SIGTERM instant may end CANCELLED: a
   known drain defect of the orchestrator, see drain()).

GRACE_CONTAINERS_BUILD=none GRACE_IMAGE_TAG=0.1.0 runs the stack on the images
that `scripts/containers.sh build` made (the multi-stage Dockerfiles) instead.

Skips (exit 77) with the reason when the binaries are not built, when podman
or mmdebstrap cannot be installed, when the base image cannot be made (no
Debian mirror), or when podman cannot run a container here. Prints the time
of each phase (cold = tools + base image + images; warm = images cached).
GRACE_KEEP_WORK=1 keeps the working directory."""

import datetime
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "deploy"))

import deploy_common as dc  # noqa: E402
from compose_stack import Stack, podman  # noqa: E402
from deploy_common import by, check, total  # noqa: E402

SCRIPT = os.path.join(dc.SOURCE_DIR, "scripts", "containers.sh")
TAG = os.environ.get("GRACE_IMAGE_TAG", "ctest")
STAND_INS = {"redis": "grace-redis-debian:7.0", "prometheus": "grace-prometheus-debian:2.42"}
STARTED = [s.name for s in dc.SERVICES] + ["redis", "prometheus"]
SCENES_PER_ROBOT = 30  # 90 scenes in the scored batch
DRAIN_SCENES_PER_ROBOT = 400  # a batch long enough to be in flight when the stack stops
DRAIN_BATCH_SIZE, DRAIN_CONCURRENCY = 4, 4
EXPECTED_HEALTHCHECK = ["CMD", "grace", "health", "--quiet"]
UID = 10001


def script_env():
    env = dict(os.environ, GRACE_BUILD_DIR=dc.BINARY_DIR, GRACE_IMAGE_TAG=TAG)
    env.setdefault("CONTAINERS_CONF", os.path.join(dc.SOURCE_DIR, "docker", "podman", "containers.conf"))
    return env


def script(work, step, timeout=3600):
    """scripts/containers.sh STEP; (ok, seconds, log tail)."""
    t0 = time.time()
    log = os.path.join(work, f"containers-{step}.log")
    with open(log, "w") as out:
        r = subprocess.run(["bash", SCRIPT, step], stdout=out, stderr=subprocess.STDOUT, timeout=timeout,
                           env=script_env())
    with open(log) as f:
        tail = f.read()[-2500:]
    return r.returncode == 0, time.time() - t0, tail


def prepare_images(work, timings):
    """Tools, base image and images, or a skip naming what is missing."""
    for step in ("tools", "base"):
        ok, seconds, tail = script(work, step)
        timings[step] = seconds
        if not ok:
            what = {"tools": "podman, runc or mmdebstrap is not installed and could not be installed",
                    "base": "the debian:bookworm base image is missing and mmdebstrap could not make it"}[step]
            dc.skip(f"{what} (bash scripts/containers.sh {step}):\n{tail}")
    probe = podman("run", "--rm", "--network", "host", "docker.io/library/debian:bookworm-slim", "true",
                   check=False, env=script_env())
    if probe.returncode != 0:
        dc.skip(f"podman cannot run a container here: {probe.stderr.strip()[-1500:]}")
    steps = ["build-host", "stand-ins"]
    if os.environ.get("GRACE_CONTAINERS_BUILD") == "none":
        steps.remove("build-host")  # the images of `scripts/containers.sh build`, already there
        for s in dc.SERVICES:
            if podman("image", "exists", f"grace-{s.name}:{TAG}", check=False, env=script_env()).returncode != 0:
                raise RuntimeError(f"GRACE_CONTAINERS_BUILD=none, but there is no image grace-{s.name}:{TAG}")
    for step in steps:
        ok, seconds, tail = script(work, step)
        timings[step] = seconds
        if not ok:
            raise RuntimeError(f"bash scripts/containers.sh {step} failed:\n{tail}")


def host_port(address, ports):
    """compose's dns:///gate:7101 -> dns:///127.0.0.1:<gate's test port>."""
    scheme = "dns:///" if address.startswith("dns:///") else ""
    return f"{scheme}127.0.0.1:{ports[dc.host_of(address)]}"


def write_override(work, compose, grpc, metrics, redis_port, prom_port):
    """The test's compose override (JSON is YAML) and the Prometheus config."""
    services = compose["services"]
    over = {}
    for s in dc.SERVICES:
        over[s.name] = {"network_mode": "host", "environment": {
            "GRACE_LISTEN": f"127.0.0.1:{grpc[s.name]}", "GRACE_METRICS_LISTEN": f"127.0.0.1:{metrics[s.name]}"}}
    orch_env = services["orchestrator"]["environment"]
    for s in dc.SERVICES[1:]:
        over["orchestrator"]["environment"][s.target_flag] = host_port(orch_env[s.target_flag], grpc)
    over["llm"]["environment"]["GRACE_CACHE_L2"] = f"redis://127.0.0.1:{redis_port}"
    over["redis"] = {
        "image": STAND_INS["redis"], "network_mode": "host",
        "command": services["redis"]["command"] + ["--bind", "127.0.0.1", "--port", str(redis_port)],
        "healthcheck": {"test": ["CMD", "redis-cli", "-p", str(redis_port), "ping"]},
    }
    with open(os.path.join(dc.DEPLOY, "prometheus", "prometheus.yml")) as f:
        prom_cfg = yaml.safe_load(f)
    prom_cfg["global"].update({"scrape_interval": "1s", "evaluation_interval": "1s"})
    addresses = {f"{s.name}:{s.metrics_port}": f"127.0.0.1:{metrics[s.name]}" for s in dc.SERVICES}
    addresses["localhost:9090"] = f"127.0.0.1:{prom_port}"
    for job in prom_cfg["scrape_configs"]:
        for sc in job["static_configs"]:
            sc["targets"] = [addresses[t] for t in sc["targets"]]
    prom_path = os.path.join(work, "prometheus.yml")
    with open(prom_path, "w") as f:
        json.dump(prom_cfg, f, indent=2)
    os.chmod(prom_path, 0o644)
    over["prometheus"] = {
        "image": STAND_INS["prometheus"], "network_mode": "host",
        "command": services["prometheus"]["command"] + [f"--web.listen-address=127.0.0.1:{prom_port}"],
        "volumes": [f"{prom_path}:/etc/prometheus/prometheus.yml:ro"],
    }
    path = os.path.join(work, "compose.override.yaml")
    with open(path, "w") as f:
        json.dump({"services": over}, f, indent=2)
    return path


def proc_status(pid):
    fields = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            k, _, v = line.partition(":")
            fields[k] = v.split()
    return fields


def check_health(stack):
    for name in [s.name for s in dc.SERVICES] + ["redis"]:
        stack.wait_healthy(name, 90)
        info = stack.inspect(name)
        status = info["State"].get("Health", {}).get("Status") or info["State"].get("Healthcheck", {}).get("Status")
        check(status == "healthy", f"{name}: health check passes ({status})")
    for s in dc.SERVICES:
        test = stack.inspect(s.name)["Config"].get("Healthcheck", {}).get("Test")
        check(test == EXPECTED_HEALTHCHECK, f"{s.name}: the image's HEALTHCHECK is {test}")


def check_users(stack):
    for s in dc.SERVICES:
        pid = stack.inspect(s.name)["State"]["Pid"]
        st = proc_status(pid)
        check(st["Uid"] == [str(UID)] * 4 and st["Gid"] == [str(UID)] * 4,
              f"{s.name}: pid {pid} runs as uid {st['Uid']} gid {st['Gid']} (non-root {UID})")
        check(int(st["CapEff"][0], 16) == 0 and st.get("NoNewPrivs") == ["1"],
              f"{s.name}: no capabilities (CapEff {st['CapEff'][0]}), no_new_privs {st.get('NoNewPrivs')}")
        root = podman("exec", stack.container(s.name), "sh", "-c", "touch /probe", check=False)
        tmp = podman("exec", stack.container(s.name), "sh", "-c", "touch /tmp/probe && rm /tmp/probe", check=False)
        check(root.returncode != 0 and "Read-only" in root.stderr and tmp.returncode == 0,
              f"{s.name}: root file system read-only, /tmp writable ({root.stderr.strip()})")


def check_prometheus(prom, scored):
    t0 = time.time()
    while not prom.ready() and time.time() - t0 < 60:
        time.sleep(0.5)
    jobs = {s.k8s_name for s in dc.SERVICES}
    up = prom.wait_for('up{job=~"grace-.*"}', lambda r: len(r) == 4 and all(v == 1 for v in r.values()), timeout=60)
    check(set(by(up, "job")) == jobs and all(v == 1 for v in up.values()),
          f"Prometheus in the stack scrapes all four services: {by(up, 'job')}")
    routes = prom.wait_for("sum(grace_route_total)", lambda r: total(r) >= scored, timeout=30)
    check(total(routes) == scored, f"grace_route_total in Prometheus counts the batch: {total(routes)} of {scored}")
    builds = by(prom.query("grace_build_info"), "service")
    check(set(builds) == {s.name for s in dc.SERVICES}, f"grace_build_info of each service: {sorted(builds)}")
    rules = [r for g in prom.api("rules")["data"]["groups"] for r in g["rules"]]
    bad = [(r["name"], r.get("lastError")) for r in rules if r.get("health") not in ("ok", "unknown")]
    check(rules and not bad, f"the {len(rules)} rules of alerts.yml load and evaluate: {bad}")


def in_order(text, *needles):
    at = 0
    for n in needles:
        at = text.find(n, at)
        if at < 0:
            return False
        at += len(n)
    return True


def drain_ms(logs, service):
    """Milliseconds from the SIGTERM log line to the "stopped" one (spdlog
    timestamps), or None."""
    stamps = {}
    for line in logs.splitlines():
        for key, needle in (("term", "SIGTERM: draining"), ("stopped", f"{service} stopped")):
            if needle in line:
                try:
                    stamps[key] = datetime.datetime.fromisoformat(line.split()[0])
                except ValueError:
                    pass
    if len(stamps) < 2:
        return None
    return (stamps["stopped"] - stamps["term"]).total_seconds() * 1000


def drain(stack, cli, orch, scenes, work):
    """Stops the stack service by service (as `docker compose stop` does,
    dependents first) while a batch is in flight."""
    out = os.path.join(work, "drain.jsonl")
    log = open(os.path.join(work, "drain-batch.log"), "w")
    batch = subprocess.Popen([cli, "batch", "--orchestrator", orch, "--in", scenes, "--out", out, "--quiet",
                              "--batch-size", str(DRAIN_BATCH_SIZE), "--concurrency", str(DRAIN_CONCURRENCY),
                              "--max-attempts", "1"],
                             stdout=log, stderr=subprocess.STDOUT)
    deadline = time.time() + 60
    while time.time() < deadline and batch.poll() is None:
        if os.path.exists(out) and len(dc.records(out)) >= 40:
            break
        time.sleep(0.05)
    in_flight = batch.poll() is None
    check(in_flight, "the drain batch is still running when the stack is told to stop")
    stop_s = {}
    for name in reversed(stack.order(STARTED)):
        stop_s[name] = stack.stop(name)
    try:
        batch.wait(60)
    except subprocess.TimeoutExpired:
        batch.kill()
        batch.wait()
    log.close()
    print("stop seconds: " + json.dumps({k: round(v, 2) for k, v in stop_s.items()}), flush=True)
    in_process = {s.name: drain_ms(stack.logs(s.name), s.name) for s in dc.SERVICES}
    print("SIGTERM to stopped, in the service (ms): " + json.dumps(in_process), flush=True)
    for s in dc.SERVICES:
        state = stack.inspect(s.name)["State"]
        grace_s = dc.load_yaml_docs(os.path.join(dc.DEPLOY, "compose.yaml"))[0]["services"][s.name]
        limit = float(grace_s["stop_grace_period"].rstrip("s"))
        logs = stack.logs(s.name)
        check(state["ExitCode"] == 0 and not state.get("OOMKilled") and stop_s[s.name] < limit,
              f"{s.name}: SIGTERM -> exit {state['ExitCode']} after {stop_s[s.name]:.2f} s "
              f"(stop_grace_period {limit:.0f} s)")
        check(in_order(logs, "SIGTERM: draining in-flight calls", "health: NOT_SERVING", f"{s.name} stopped"),
              f"{s.name}: logged the drain in order (SIGTERM, NOT_SERVING, stopped)")
    recs = dc.records(out) if os.path.exists(out) else []
    ok = [r for r in recs if not r.get("error")]
    codes = {r["error"]["code"] for r in recs if r.get("error")}
    distinct = len({r.get("scene_id") for r in recs})
    print(f"drain batch: {len(ok)} answered, {len(recs) - len(ok)} refused, codes {sorted(codes)}", flush=True)
    for code in sorted(codes):
        sample = [r["error"] for r in recs if r.get("error") and r["error"]["code"] == code]
        print(f"  {code}: {len(sample)} scenes, e.g. {json.dumps(sample[0])}", flush=True)
    # Seen in about 1 of 6 runs before the fix: up to one round of calls
    # (concurrency x batch size) in flight at the orchestrator's SIGTERM ended
    # CANCELLED (bare message, 14 ms from SIGTERM to stopped). The cause: gRPC's
    # Server::Shutdown cancels the calls that have arrived but are not yet
    # matched to a handler. Server::Drain now refuses calls with UNAVAILABLE
    # first and shuts down once none arrives (regression test:
    # integration_resilience_test Shutdown.SigtermUnderLoad...). The tolerance
    # stays, printed: with the fix, 1-2 calls per drain that reach a
    # connection in the instant of gRPC 1.51's Shutdown still end CANCELLED,
    # never started (that test allows them too, README "Reliability").
    cancelled = [i for i, r in enumerate(recs) if r.get("error") and r["error"]["code"] == "CANCELLED"]
    if cancelled:
        print(f"NOTE {len(cancelled)} scenes CANCELLED at the orchestrator's SIGTERM instead of drained "
              f"(known defect, tolerated up to {DRAIN_CONCURRENCY * DRAIN_BATCH_SIZE})", flush=True)
    check(len(ok) > 0 and codes <= {"UNAVAILABLE", "CANCELLED"}
          and len(cancelled) <= DRAIN_CONCURRENCY * DRAIN_BATCH_SIZE,
          f"calls in flight were answered, later ones refused with UNAVAILABLE: {sorted(codes)}")
    check(distinct == len(recs), f"one record per scene in the drain batch ({distinct} scenes, {len(recs)} records)")


def main():
    missing = [s.build_path for s in dc.SERVICES if not s.built()]
    cli = dc.grace_cli()
    if not cli:
        missing.append(dc.GRACE_CLI)
    if missing:
        dc.skip("not built in " + dc.BINARY_DIR + ": " + ", ".join(missing))

    work = tempfile.mkdtemp(prefix="grace-containers-")
    os.chmod(work, 0o755)
    timings = {}
    started = time.time()
    stack = None
    try:
        prepare_images(work, timings)
        os.environ["CONTAINERS_CONF"] = script_env()["CONTAINERS_CONF"]

        t0 = time.time()
        models = os.path.join(work, "models")
        os.makedirs(models)
        scenes = dc.synth_twin(cli, work, "twin", 5, SCENES_PER_ROBOT)
        drain_scenes = dc.synth_twin(cli, work, "drain-twin", 6, DRAIN_SCENES_PER_ROBOT)
        dc.train_artifacts(cli, work, scenes, models)
        os.chmod(models, 0o755)
        for f in os.listdir(models):
            os.chmod(os.path.join(models, f), 0o644)
        timings["artifacts"] = time.time() - t0

        names = [s.name for s in dc.SERVICES]
        grpc = {n: dc.free_port() for n in names}
        metrics = {n: dc.free_port() for n in names}
        redis_port, prom_port = dc.free_port(), dc.free_port()
        compose_path = os.path.join(dc.DEPLOY, "compose.yaml")
        compose = dc.load_yaml_docs(compose_path)[0]
        override = write_override(work, compose, grpc, metrics, redis_port, prom_port)
        env = {"GRACE_MODELS_DIR": models, "GRACE_IMAGE_TAG": TAG}
        stack = Stack(f"grace-ctest-{os.getpid()}", [compose_path, override], env, dc.DEPLOY)

        t0 = time.time()
        stack.up(STARTED)
        check_health(stack)
        timings["up_to_healthy"] = time.time() - t0
        check_users(stack)

        orch = f"127.0.0.1:{grpc['orchestrator']}"
        t0 = time.time()
        out = os.path.join(work, "batch.jsonl")
        dc.run([cli, "batch", "--orchestrator", orch, "--in", scenes, "--out", out, "--quiet", "--batch-size", "8"],
               work, "batch")
        timings["batch"] = time.time() - t0
        recs = dc.records(out)
        scored = dc.ok_records(out)
        check(scored == len(recs) and scored > 0,
              f"grace batch through the orchestrator container: {scored} of {len(recs)} scenes answered")
        keys = podman("exec", stack.container("redis"), "redis-cli", "-p", str(redis_port), "dbsize").stdout.strip()
        check(keys.isdigit() and int(keys) > 0, f"the llm's answers are in the stack's Redis: {keys} keys")

        check_prometheus(dc.PrometheusApi(f"http://127.0.0.1:{prom_port}"), scored)

        t0 = time.time()
        drain(stack, cli, orch, drain_scenes, work)
        timings["drain"] = time.time() - t0
    except Exception:
        if stack:
            for name in stack.started:
                print(f"--- {name} log (tail)\n" + stack.logs(name)[-1500:], flush=True)
        raise
    finally:
        if stack:
            stack.down()
        if os.environ.get("GRACE_KEEP_WORK"):
            print("work dir kept: " + work)
        else:
            shutil.rmtree(work, ignore_errors=True)
    timings["total"] = time.time() - started
    print("seconds: " + json.dumps({k: round(v, 1) for k, v in timings.items()}), flush=True)
    if dc.FAILURES:
        print(f"{len(dc.FAILURES)} check(s) failed")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
