"""Shared helpers of the deploy/ tests: repository paths, the four services,
YAML loading and parsing of the services' --help output (CLI11)."""

import os
import re
import subprocess
import sys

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
