"""Shared helpers of the deploy/ tests: repository paths, the four services,
YAML loading, parsing of the services' --help output (CLI11), and for the live
tests (tests/deploy/prometheus_scrape_test.py, tests/containers/): check
bookkeeping, commands with logs, free loopback ports, the small twin with
quickly trained artifacts, and Prometheus' HTTP API."""

import json
import os
import re
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request

import yaml

SKIP = 77  # ctest SKIP_RETURN_CODE

SOURCE_DIR = os.environ.get("GRACE_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
BINARY_DIR = os.environ.get("GRACE_BINARY_DIR", os.path.join(SOURCE_DIR, "build"))
DEPLOY = os.path.join(SOURCE_DIR, "deploy")


class Service:
    def __init__(self, name, binary, build_path, grpc_port, metrics_port, target_flag):
        self.name = name  # compose service, k8s component, Dockerfile stem, `service` label
        self.binary = binary
        self.build_path = build_path  # relative to the build dir
        self.grpc_port = grpc_port
        self.metrics_port = metrics_port
        self.target_flag = target_flag  # the orchestrator's flag naming this backend

    @property
    def k8s_name(self):
        return "grace-" + self.name

    @property
    def dockerfile(self):
        return os.path.join(SOURCE_DIR, "docker", self.name + ".Dockerfile")

    def built(self):
        return executable(os.path.join(BINARY_DIR, self.build_path))


SERVICES = [
    Service("orchestrator", "grace-orchestrator", "services/orchestrator/grace-orchestrator", 7100, 9100, None),
    Service("gate", "grace-gate", "services/gate/grace-gate", 7101, 9101, "GRACE_GATE"),
    Service("llm", "grace-llm", "services/llm/grace-llm", 7102, 9102, "GRACE_LLM"),
    Service("autoencoder", "grace-autoencoder", "services/autoencoder/grace-autoencoder", 7103, 9103, "GRACE_AUTOENCODER"),
]
BY_NAME = {s.name: s for s in SERVICES}
GRACE_CLI = "tools/grace"


def executable(path):
    return path if os.path.isfile(path) and os.access(path, os.X_OK) else None


def grace_cli():
    return executable(os.path.join(BINARY_DIR, GRACE_CLI))


def load_yaml_docs(path):
    with open(path, encoding="utf-8") as f:
        return [d for d in yaml.safe_load_all(f) if d is not None]


class Help:
    """Options of one binary as its CLI11 --help shows them."""

    def __init__(self, text):
        self.text = text
        self.flags = {}  # "--listen" -> {"default": "0.0.0.0:7101" or None, "env": "GRACE_LISTEN" or None}
        for line in text.splitlines():
            m = re.match(r"\s+((?:-\w,)?--[\w-]+(?:,--[\w-]+)*)(.*)$", line)
            if not m:
                continue
            names = [n for n in m.group(1).split(",") if n.startswith("--")]
            rest = m.group(2)
            # CLI11 2.x prints "TYPE=default", older versions "TYPE [default]".
            default = re.match(r"\s+\S*?=(\S+)", rest) or re.search(r"\[([^\]]*)\]", rest)
            env = re.search(r"\(Env:(\w+)\)", rest)
            for n in names:
                self.flags[n] = {"default": default.group(1) if default else None, "env": env.group(1) if env else None}
        # An Env tag can sit on a continuation line of a long description.
        self.envs = set(re.findall(r"\(Env:(\w+)\)", text))

    def default_port(self, flag):
        d = self.flags.get(flag, {}).get("default")
        if not d or ":" not in d:
            return None
        return int(d.rsplit(":", 1)[1])


def run_help(path, *args):
    out = subprocess.run([path, *args, "--help"], capture_output=True, text=True, timeout=30)
    return Help(out.stdout + out.stderr)


def port_of(address):
    """Port of host:port, dns:///name:port or a comma list's first entry."""
    first = address.split(",")[0]
    return int(first.rsplit(":", 1)[1])


def host_of(address):
    first = address.split(",")[0]
    if first.startswith("dns:///"):
        first = first[len("dns:///"):]
    return first.rsplit(":", 1)[0]


def skip(message):
    print("SKIPPED: " + message)
    sys.exit(SKIP)


# ------------------------------------------------------------ live tests

FAILURES = []


def check(cond, message):
    """Prints and records one check; the live tests exit 1 if any failed."""
    print(("ok   " if cond else "FAIL ") + message, flush=True)
    if not cond:
        FAILURES.append(message)
    return cond


def run(argv, work, name, timeout=300, env=None):
    """Runs a command to completion with its output in work/name.log; raises
    with the log's tail when it fails."""
    log = os.path.join(work, name + ".log")
    with open(log, "w") as out:
        r = subprocess.run(argv, stdout=out, stderr=subprocess.STDOUT, timeout=timeout, env=env)
    if r.returncode != 0:
        with open(log) as f:
            tail = f.read()[-3000:]
        raise RuntimeError(f"{' '.join(argv)} failed (exit {r.returncode}); {log}:\n{tail}")
    return log


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def twin_annotations(twin_dir):
    """The annotation file `grace data synth` wrote (the scenes to batch)."""
    for name in sorted(os.listdir(twin_dir)):
        if name.endswith((".csv", ".jsonl")) and "annotation" in name:
            return os.path.join(twin_dir, name)
    for name in sorted(os.listdir(twin_dir)):
        if name.endswith((".csv", ".jsonl")):
            return os.path.join(twin_dir, name)
    raise RuntimeError(f"no dataset file in {twin_dir}: {os.listdir(twin_dir)}")


def synth_twin(cli, work, name, seed, scenes_per_robot):
    """A small digital twin (grace data synth); returns its annotation file."""
    twin = os.path.join(work, name)
    run([cli, "data", "synth", "--seed", str(seed), "--out", twin, "--scenes-per-robot", str(scenes_per_robot),
         "--generate"], work, "synth-" + name)
    return twin_annotations(twin)


def train_artifacts(cli, work, scenes, models_dir):
    """gate.model and autoencoder.model in models_dir, trained quickly (LR
    gate without CV; fewer autoencoder epochs when the trainer has the flag)."""
    run([cli, "train", "gate", "--data", scenes, "--model", "lr", "--no-cv", "--candidates", "1",
         "--out", os.path.join(models_dir, "gate.model")], work, "train-gate")
    ae_help = run_help(cli, "train", "autoencoder")
    if "--max-epochs" in ae_help.flags:
        run([cli, "train", "autoencoder", "--data", scenes, "--llm", "flan-t5-xxl", "--max-epochs", "20",
             "--out", os.path.join(models_dir, "autoencoder.model")], work, "train-ae")


def records(path):
    """The JSONL records `grace batch` wrote."""
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def ok_records(path):
    return sum(1 for r in records(path) if not r.get("error"))


def by(result, label):
    return {dict(k).get(label): v for k, v in result.items()}


def total(result):
    return sum(result.values())


class PrometheusApi:
    """Prometheus' HTTP API at base (http://127.0.0.1:PORT)."""

    def __init__(self, base):
        self.base = base

    def ready(self):
        try:
            with urllib.request.urlopen(self.base + "/-/ready", timeout=1) as r:
                return r.status == 200
        except OSError:
            return False

    def api(self, path, **params):
        url = self.base + "/api/v1/" + path + ("?" + urllib.parse.urlencode(params) if params else "")
        try:
            with urllib.request.urlopen(url, timeout=10) as r:
                body = json.load(r)
        except urllib.error.HTTPError as e:
            body = json.load(e)
        return body

    def query(self, expr):
        """{frozenset(labels): value} of an instant query; raises on a query error."""
        body = self.api("query", query=expr)
        if body.get("status") != "success":
            raise ValueError(f"{expr}: {body.get('errorType')}: {body.get('error')}")
        data = body["data"]
        if data["resultType"] == "scalar":
            return {frozenset(): float(data["result"][1])}
        return {frozenset(s["metric"].items()): float(s["value"][1]) for s in data["result"]}

    def wait_for(self, expr, predicate, timeout=30):
        """Polls until predicate(result) holds; returns the last result."""
        deadline = time.time() + timeout
        while True:
            result = self.query(expr)
            if predicate(result) or time.time() > deadline:
                return result
            time.sleep(0.5)
