"""A real Prometheus scraping the four services during a batch.

Starts the stack with `grace up --detach` (small twin, quickly trained
artifacts, sim LLM, SQLite L2), writes a scrape config for the four metrics
ports, runs /usr/bin/prometheus on a free loopback port with deploy/'s
alerts.yml and a 1 s scrape and evaluation interval, scores the twin twice
with `grace batch`, then asks Prometheus' HTTP API for what the dashboard and
the alerts use: request rate by route, cache hit ratio by tier, backend
errors, latency histograms, model and build info; every dashboard query must
evaluate, every rule must evaluate without error. Finally the gate is stopped
and `up` and GraceServiceDown must notice.

Skips (exit 77) only when a service binary or the grace CLI is not built.
GRACE_KEEP_WORK=1 keeps the working directory for inspection."""

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import deploy_common as dc
from deploy_common import by, check, total

ROUTES = {"ROUTE_CERTAIN", "ROUTE_UNCERTAIN_CORRECTED", "ROUTE_UNCERTAIN_NEEDS_EXPLANATION"}
SCENES_PER_ROBOT = 30  # 3 robots: 90 scenes per batch


class Prometheus(dc.PrometheusApi):
    """/usr/bin/prometheus on a free loopback port, 1 s scrapes of targets."""

    def __init__(self, work, targets, rules):
        self.port = dc.free_port()
        super().__init__(f"http://127.0.0.1:{self.port}")
        cfg = {
            "global": {"scrape_interval": "1s", "evaluation_interval": "1s", "scrape_timeout": "900ms"},
            "rule_files": [rules],
            "scrape_configs": [{"job_name": job, "static_configs": [{"targets": [t]}]} for job, t in targets.items()],
        }
        self.config = os.path.join(work, "prometheus.yml")
        with open(self.config, "w") as f:
            json.dump(cfg, f, indent=2)  # JSON is YAML
        subprocess.run(["promtool", "check", "config", self.config], check=True, capture_output=True)
        self.log = open(os.path.join(work, "prometheus.log"), "w")
        self.proc = subprocess.Popen(
            ["prometheus", f"--config.file={self.config}", f"--storage.tsdb.path={os.path.join(work, 'tsdb')}",
             f"--web.listen-address=127.0.0.1:{self.port}", "--log.level=warn"],
            stdout=self.log, stderr=subprocess.STDOUT)
        deadline = time.time() + 30
        while time.time() < deadline:
            if self.ready():
                return
            if self.proc.poll() is not None:
                break
            time.sleep(0.2)
        raise RuntimeError(f"prometheus did not get ready on port {self.port}; see {self.log.name}")

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.log.close()


def vm_rss_kib(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return None


def main():
    missing = [s.build_path for s in dc.SERVICES if not s.built()]
    cli = dc.grace_cli()
    if not cli:
        missing.append(dc.GRACE_CLI)
    if missing:
        dc.skip("not built in " + dc.BINARY_DIR + ": " + ", ".join(missing))
    for tool in ("prometheus", "promtool"):
        if not shutil.which(tool):
            print(f"FAIL: {tool} is not installed (Debian package prometheus, .ci/packages.txt)")
            return 1

    work = tempfile.mkdtemp(prefix="grace-prom-")
    stack_dir = os.path.join(work, "stack")
    os.makedirs(stack_dir)
    prom = None
    started = time.time()
    try:
        # Small twin and quickly trained artifacts, so the test stays fast.
        scenes = dc.synth_twin(cli, work, "twin", 5, SCENES_PER_ROBOT)
        dc.train_artifacts(cli, work, scenes, stack_dir)
        print(f"artifacts ready after {time.time() - started:.1f} s", flush=True)

        procs = start_services(work, stack_dir)
        for s in dc.SERVICES:
            check(s.name in procs, f"{s.binary} started and SERVING ({sorted(procs)})")
        idle_rss = {n: vm_rss_kib(p["pid"]) for n, p in procs.items()}
        print("idle VmRSS KiB: " + json.dumps(idle_rss), flush=True)

        # `grace health` (the images' HEALTHCHECK) against the live services,
        # by flag and through GRACE_LISTEN with a wildcard host, as in a container.
        for n, p in procs.items():
            rc = subprocess.run([cli, "health", "--quiet", "--addr", f"127.0.0.1:{p['grpc']}"]).returncode
            check(rc == 0, f"grace health --addr 127.0.0.1:{p['grpc']} ({n}) exits 0 (SERVING): {rc}")
        env = dict(os.environ, GRACE_LISTEN=f"0.0.0.0:{procs['gate']['grpc']}")
        rc = subprocess.run([cli, "health", "--quiet"], env=env).returncode
        check(rc == 0, f"grace health with GRACE_LISTEN=0.0.0.0:{procs['gate']['grpc']} exits 0: {rc}")

        targets = {f"grace-{n}": f"127.0.0.1:{p['metrics']}" for n, p in procs.items()}
        prom = Prometheus(work, targets, os.path.join(dc.DEPLOY, "prometheus", "alerts.yml"))
        up = prom.wait_for('up{job=~"grace-.*"}', lambda r: len(r) == 4 and all(v == 1 for v in r.values()))
        check(len(up) == 4 and all(v == 1 for v in up.values()), f"all four targets up: {by(up, 'job')}")

        orch = f"127.0.0.1:{procs['orchestrator']['grpc']}"
        out1, out2 = os.path.join(work, "batch1.jsonl"), os.path.join(work, "batch2.jsonl")
        t0 = time.time()
        dc.run([cli, "batch", "--orchestrator", orch, "--in", scenes, "--out", out1, "--quiet", "--batch-size", "8",
             "--summary-json", os.path.join(work, "summary1.json")], work, "batch1")
        batch1_s = time.time() - t0
        # Series appear on a service's first call; let Prometheus scrape them
        # before the second pass, so rates over the window see an increase.
        time.sleep(3)
        # The same scenes again: the LLM answers now come from the L1 cache.
        dc.run([cli, "batch", "--orchestrator", orch, "--in", scenes, "--out", out2, "--quiet", "--batch-size", "8",
             "--summary-json", os.path.join(work, "summary2.json")], work, "batch2")
        scored = sum(dc.ok_records(p) for p in (out1, out2))
        check(scored > 0, f"the two batches scored {scored} scenes (first took {batch1_s:.2f} s)")
        time.sleep(3)  # a few scrapes after the last call
        busy_rss = {n: vm_rss_kib(p["pid"]) for n, p in procs.items()}
        print("VmRSS KiB after two batches: " + json.dumps(busy_rss), flush=True)

        # Routes: the orchestrator counted every scene once, by a known route.
        routes = prom.wait_for("sum by (route) (grace_route_total)", lambda r: total(r) >= scored)
        check(total(routes) == scored, f"grace_route_total sums to the scenes scored: {by(routes, 'route')} vs {scored}")
        check(set(by(routes, "route")) <= ROUTES, f"route labels are the Route enum names: {set(by(routes, 'route'))}")
        rate = prom.query("sum by (route) (rate(grace_route_total[1m]))")
        check(total(rate) > 0 and all(v >= 0 for v in rate.values()),
              f"request rate by route > 0: {by(rate, 'route')}")

        # Cache: misses on the first pass, L1 hits on the second.
        lookups = prom.query("sum by (tier, result) (grace_llm_cache_lookups_total)")
        lk = {(dict(k).get("tier"), dict(k).get("result")): v for k, v in lookups.items()}
        check(lk.get(("l1", "miss"), 0) > 0 and lk.get(("l1", "hit"), 0) > 0,
              f"L1 lookups have misses and hits: {lk}")
        ratio = by(prom.query('sum by (tier) (grace_llm_cache_lookups_total{result="hit"}) / sum by (tier) '
                              '(grace_llm_cache_lookups_total{result=~"hit|miss|error"})'), "tier")
        check("l1" in ratio and 0.3 <= ratio["l1"] < 1,
              f"L1 hit ratio after a repeated batch is in [0.3, 1): {ratio}")
        check("sqlite" in ratio and all(0 <= v <= 1 for v in ratio.values() if not math.isnan(v)),
              f"hit ratio per tier within [0, 1], SQLite tier present: {ratio}")

        # Backends: the sim LLM and the orchestrator's backends answered, no errors.
        llm_codes = by(prom.query("sum by (code) (grace_llm_backend_requests_total)"), "code")
        check(llm_codes.get("OK", 0) > 0, f"LLM backend queries OK > 0: {llm_codes.get('OK')}")
        check(sum(v for c, v in llm_codes.items() if c != "OK") == 0, "no LLM backend errors")
        check(llm_codes.get("OK", 0) <= lk.get(("l1", "miss"), 0),
              "backend queries happen only on L1 misses")
        ob = prom.query("sum by (backend, code) (grace_orchestrator_backend_requests_total)")
        ob_ok = {dict(k)["backend"]: v for k, v in ob.items() if dict(k).get("code") == "OK"}
        check(ob_ok.get("gate", 0) > 0 and ob_ok.get("llm", 0) > 0, f"orchestrator -> gate, llm OK: {ob_ok}")
        check(sum(v for k, v in ob.items() if dict(k).get("code") != "OK") == 0,
              f"no orchestrator backend errors: {[dict(k) for k in ob]}")

        # RPC metrics of every service, latency histograms with sane quantiles.
        reqs = by(prom.query('sum by (service) (grace_rpc_requests_total{code="OK",method!="Check"})'), "service")
        for s in dc.SERVICES:
            if s.name == "autoencoder" and total(prom.query('grace_route_total{route="ROUTE_UNCERTAIN_CORRECTED"}')) == 0:
                continue  # the autoencoder is called only for uncertain scenes with explanations
            check(reqs.get(s.name, 0) > 0, f"grace_rpc_requests_total OK for {s.name}: {reqs.get(s.name)}")
        p99 = by(prom.query('histogram_quantile(0.99, sum by (service, le) '
                            '(rate(grace_rpc_duration_seconds_bucket{method!~"Check|Watch|ServerReflectionInfo"}[1m])))'),
                 "service")
        for svc, v in p99.items():
            if not math.isnan(v):
                check(0 < v <= 10, f"p99 latency of {svc} within the buckets: {v * 1000:.2f} ms")
        p50 = by(prom.query('histogram_quantile(0.5, sum by (service, le) '
                            '(rate(grace_rpc_duration_seconds_bucket{method!~"Check|Watch|ServerReflectionInfo"}[1m])))'),
                 "service")
        print("p50 s: " + json.dumps(p50) + "  p99 s: " + json.dumps(p99), flush=True)
        backend_p99 = prom.query("histogram_quantile(0.99, sum by (backend, le) "
                                 "(rate(grace_llm_backend_duration_seconds_bucket[1m])))")
        print("LLM backend p99 s: " + json.dumps(by(backend_p99, "backend")), flush=True)

        models = prom.query("grace_model_info")
        model_services = {dict(k)["service"] for k, v in models.items() if v == 1}
        check({"gate", "autoencoder"} <= model_services, f"grace_model_info for gate and autoencoder: {model_services}")
        builds = by(prom.query("grace_build_info"), "service")
        check(set(builds) == {s.name for s in dc.SERVICES}, f"grace_build_info for each service: {set(builds)}")

        check_dashboard(prom)
        check_rules(prom)

        # A service going away: up drops to 0 and GraceServiceDown goes pending.
        os.kill(procs["gate"]["pid"], signal.SIGTERM)
        down = prom.wait_for('up{job="grace-gate"}', lambda r: r and all(v == 0 for v in r.values()), timeout=20)
        check(down and all(v == 0 for v in down.values()), f"up{{job=grace-gate}} is 0 after the gate stopped: {down}")
        rc = subprocess.run([cli, "health", "--quiet", "--addr", f"127.0.0.1:{procs['gate']['grpc']}",
                             "--timeout-ms", "500"]).returncode
        check(rc == 2, f"grace health on the stopped gate exits 2 (unreachable): {rc}")
        alert = None
        deadline = time.time() + 15
        while time.time() < deadline and alert is None:
            for a in prom.api("alerts")["data"]["alerts"]:
                if a["labels"].get("alertname") == "GraceServiceDown" and a["labels"].get("job") == "grace-gate":
                    alert = a
            time.sleep(0.5)
        check(alert is not None and alert["state"] in ("pending", "firing"),
              f"GraceServiceDown for grace-gate: {alert and alert['state']}")
        print(f"test took {time.time() - started:.1f} s", flush=True)
    finally:
        if prom:
            prom.stop()
        stop_services()
        if os.environ.get("GRACE_KEEP_WORK"):
            print("work dir kept: " + work)
        else:
            shutil.rmtree(work, ignore_errors=True)
    if dc.FAILURES:
        print(f"{len(dc.FAILURES)} check(s) failed")
        return 1
    return 0


CHILDREN = []


def spawn(argv, log_path):
    log = open(log_path, "w")
    p = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    CHILDREN.append((p, log))
    return p


def read_port_file(path, proc, timeout=60):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if os.path.exists(path):
            with open(path) as f:
                return json.load(f)
        if proc.poll() is not None:
            raise RuntimeError(f"{proc.args[0]} exited with {proc.returncode} before binding; see its log")
        time.sleep(0.1)
    raise RuntimeError(f"{proc.args[0]} wrote no port file {path} in {timeout} s")


def start_services(work, stack_dir):
    """The four binaries on loopback with ephemeral ports (--port-file), the
    backends first, then the orchestrator pointing at them; returns
    {name: {"pid", "grpc", "metrics"}} once every one is SERVING."""
    cli = dc.grace_cli()
    common = ["--listen", "127.0.0.1:0", "--metrics-listen", "127.0.0.1:0", "--log-level", "info",
              "--shutdown-grace-ms", "2000"]
    extra = {
        "gate": ["--model", os.path.join(stack_dir, "gate.model")],
        "autoencoder": ["--model", os.path.join(stack_dir, "autoencoder.model")],
        "llm": ["--backend", "sim", "--sim-preset", "flan-t5-xxl",
                "--cache-l2", "sqlite:" + os.path.join(work, "llm-cache.sqlite")],
    }
    procs = {}
    handles = {}
    for s in dc.SERVICES[1:]:
        port_file = os.path.join(stack_dir, s.name + ".port.json")
        handles[s.name] = spawn([s.built(), *common, "--port-file", port_file, *extra[s.name]],
                                os.path.join(stack_dir, s.name + ".log"))
        procs[s.name] = read_port_file(port_file, handles[s.name])
    orch = dc.BY_NAME["orchestrator"]
    port_file = os.path.join(stack_dir, "orchestrator.port.json")
    backends = [f"--{flag}" for flag in ("gate", "llm", "autoencoder")]
    addrs = [f"127.0.0.1:{procs[n]['grpc']}" for n in ("gate", "llm", "autoencoder")]
    argv = [orch.built(), *common, "--port-file", port_file]
    for flag, addr in zip(backends, addrs):
        argv += [flag, addr]
    handles["orchestrator"] = spawn(argv, os.path.join(stack_dir, "orchestrator.log"))
    procs["orchestrator"] = read_port_file(port_file, handles["orchestrator"])
    for name, p in procs.items():
        rc = subprocess.run([cli, "health", "--quiet", "--addr", f"127.0.0.1:{p['grpc']}", "--wait-ms", "60000"]).returncode
        if rc != 0:
            raise RuntimeError(f"{name} did not become SERVING (grace health exit {rc}); see {stack_dir}/{name}.log")
    return procs


def stop_services():
    for p, log in reversed(CHILDREN):
        if p.poll() is None:
            p.terminate()
    for p, log in reversed(CHILDREN):
        try:
            p.wait(15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
        log.close()


def check_dashboard(prom):
    with open(os.path.join(dc.DEPLOY, "grafana", "dashboards", "grace.json")) as f:
        dash = json.load(f)
    may_be_empty = {"Errors per second by service and code"}
    for p in dash["panels"]:
        for t in p.get("targets", []):
            expr = t["expr"].replace("$__rate_interval", "1m").replace("$service", ".*")
            try:
                result = prom.query(expr)
            except ValueError as e:
                check(False, f"dashboard panel '{p['title']}' query fails: {e}")
                continue
            if p["title"] not in may_be_empty:
                check(len(result) > 0, f"dashboard panel '{p['title']}' ({t['refId']}) has data: {len(result)} series")


def check_rules(prom):
    groups = prom.api("rules")["data"]["groups"]
    rules = [r for g in groups for r in g["rules"]]
    bad = [(r["name"], r.get("lastError")) for r in rules if r.get("health") != "ok"]
    check(rules and not bad, f"{len(rules)} rules of alerts.yml evaluate without error: {bad}")
    for rec in ("grace:route:rate5m", "grace:llm_cache_hit_ratio:rate5m", "grace:rpc_error_ratio:rate5m",
                "grace:rpc_duration_seconds:p99_5m", "grace:llm_backend_error_ratio:rate5m"):
        r = prom.wait_for(rec, lambda x: len(x) > 0, timeout=10)
        check(len(r) > 0, f"recording rule {rec} has series: {len(r)}")
    err = by(prom.query("grace:rpc_error_ratio:rate5m"), "service")
    # NaN = no calls in the window (the autoencoder between batches).
    check(err and all(v == 0 or math.isnan(v) for v in err.values()), f"error ratio 0 on a healthy stack: {err}")
    firing = [a["labels"]["alertname"] for a in prom.api("alerts")["data"]["alerts"]]
    check(not firing, f"no alert pending or firing on the healthy stack: {firing}")


if __name__ == "__main__":
    sys.exit(main())
