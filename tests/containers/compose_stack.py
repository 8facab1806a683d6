"""Runs the services of deploy/compose.yaml as podman containers, the way
`docker compose up` would, for the keys compose.yaml uses.

Why not podman-compose: Debian bookworm's podman-compose (1.0.3) always
creates a bridge network for the project and attaches every container to it,
even with `network_mode: host`, and it ignores stop_grace_period; the tests
here must keep every address on loopback. So this module reads the compose
files itself (merged as docker compose merges an override file, ${VAR:-default}
interpolated), and starts each service with `podman run --network host` in
dependency order, waiting for `condition: service_healthy`. A key it does not
know is an error, so a new key in compose.yaml (TLS certificates, ...) is
added here deliberately instead of being silently dropped."""

import json
import os
import re
import subprocess
import time

import yaml

PROJECT_LABEL = "io.grace.compose.project"

# Keys with no effect on host networking, or handled by scripts/containers.sh
# (build: the images are built before).
IGNORED_KEYS = {"build", "expose", "ports"}
KNOWN_KEYS = IGNORED_KEYS | {
    "image", "environment", "volumes", "read_only", "tmpfs", "security_opt", "cap_drop", "cap_add",
    "secrets", "stop_grace_period", "stop_signal", "command", "healthcheck", "network_mode", "depends_on",
    "restart", "user",
}
# Lists an override replaces instead of extending (docker compose's rules).
REPLACED_LISTS = {"command", "entrypoint", "test"}


def interpolate(value, env):
    """${NAME}, ${NAME:-default} and ${NAME-default} as compose expands them."""
    if isinstance(value, str):
        def sub(m):
            name, op, default = m.group(1), m.group(2), m.group(3) or ""
            v = env.get(name)
            if op == ":-":
                return v if v else default
            if op == "-":
                return v if v is not None else default
            return v or ""
        return re.sub(r"\$\{(\w+)(?:(:-|-)([^}]*))?\}", sub, value)
    if isinstance(value, list):
        return [interpolate(v, env) for v in value]
    if isinstance(value, dict):
        return {k: interpolate(v, env) for k, v in value.items()}
    return value


def as_env_dict(env):
    if isinstance(env, dict):
        return {k: "" if v is None else str(v) for k, v in env.items()}
    out = {}
    for item in env or []:
        k, _, v = item.partition("=")
        out[k] = v
    return out


def volume_target(v):
    return v.split(":")[1] if isinstance(v, str) else v["target"]


def merge(base, override, key=None):
    """docker compose's merge of an override file: mappings recursively,
    environment by variable, volumes by target path, command and
    healthcheck.test replaced, other lists extended, scalars replaced."""
    if isinstance(base, dict) and isinstance(override, dict):
        if key == "environment":
            return {**as_env_dict(base), **as_env_dict(override)}
        out = dict(base)
        for k, v in override.items():
            out[k] = merge(base[k], v, k) if k in base else v
        return out
    if isinstance(base, list) and isinstance(override, list):
        if key in REPLACED_LISTS:
            return override
        if key == "environment":
            return {**as_env_dict(base), **as_env_dict(override)}
        if key == "volumes":
            replaced = {volume_target(v) for v in override}
            return [v for v in base if volume_target(v) not in replaced] + override
        return base + [v for v in override if v not in base]
    return override


def seconds(duration):
    """'30s', '1m30s', '500ms', or a number of seconds."""
    if isinstance(duration, (int, float)):
        return float(duration)
    total = 0.0
    for n, unit in re.findall(r"(\d+(?:\.\d+)?)(ms|s|m|h)", duration):
        total += float(n) * {"ms": 0.001, "s": 1, "m": 60, "h": 3600}[unit]
    return total


def podman(*args, check=True, timeout=120, env=None):
    r = subprocess.run(["podman", *args], capture_output=True, text=True, timeout=timeout, env=env)
    if check and r.returncode != 0:
        raise RuntimeError(f"podman {' '.join(args)} failed (exit {r.returncode}): {r.stderr.strip()[-2000:]}")
    return r


class Stack:
    def __init__(self, project, files, env, project_dir):
        self.project = project
        self.env = env
        self.project_dir = project_dir  # relative bind mounts and secrets resolve here
        merged = {}
        for f in files:
            with open(f, encoding="utf-8") as fh:
                merged = merge(merged, yaml.safe_load(fh))
        self.config = interpolate(merged, env)
        self.services = self.config["services"]
        for name, svc in self.services.items():
            unknown = set(svc) - KNOWN_KEYS
            if unknown:
                raise ValueError(f"service {name}: compose keys {sorted(unknown)} are not handled by "
                                 f"tests/containers/compose_stack.py; add them there")
        self.started = []

    def container(self, service):
        return f"{self.project}_{service}_1"

    def order(self, wanted):
        """wanted and their dependencies, dependencies first."""
        out = []

        def visit(name, path):
            if name in out:
                return
            if name in path:
                raise ValueError(f"dependency cycle: {' -> '.join(path + [name])}")
            for dep in self.depends_on(name):
                visit(dep, path + [name])
            out.append(name)

        for name in wanted:
            visit(name, [])
        return out

    def depends_on(self, name):
        deps = self.services[name].get("depends_on", {})
        if isinstance(deps, list):
            return {d: "service_started" for d in deps}
        return {d: (c or {}).get("condition", "service_started") for d, c in deps.items()}

    def run_args(self, name):
        svc = self.services[name]
        if svc.get("network_mode") != "host":
            raise ValueError(f"service {name}: network_mode must be host here (loopback addresses only)")
        args = ["run", "-d", "--name", self.container(name), "--network", "host",
                "--label", f"{PROJECT_LABEL}={self.project}", "--label", f"io.grace.compose.service={name}"]
        for k, v in as_env_dict(svc.get("environment", {})).items():
            args += ["-e", f"{k}={v}"]
        if svc.get("read_only"):
            args.append("--read-only")
        for t in svc.get("tmpfs", []) if isinstance(svc.get("tmpfs", []), list) else [svc["tmpfs"]]:
            args += ["--tmpfs", t]
        for opt in svc.get("security_opt", []):
            args += ["--security-opt", opt]
        for cap in svc.get("cap_drop", []):
            args += ["--cap-drop", cap]
        for cap in svc.get("cap_add", []):
            args += ["--cap-add", cap]
        if "user" in svc:
            args += ["--user", str(svc["user"])]
        if "restart" in svc:
            args += ["--restart", svc["restart"]]
        if "stop_grace_period" in svc:
            args += ["--stop-timeout", str(int(seconds(svc["stop_grace_period"])))]
        if "stop_signal" in svc:
            args += ["--stop-signal", svc["stop_signal"]]
        for v in svc.get("volumes", []):
            args += ["-v", self.volume_arg(name, v)]
        for s in svc.get("secrets", []):
            secret = s if isinstance(s, str) else s["source"]
            target = secret if isinstance(s, str) else s.get("target", secret)
            src = self.config["secrets"][secret]["file"]
            args += ["-v", f"{self.path(src)}:/run/secrets/{target}:ro"]
        hc = svc.get("healthcheck")
        if hc:
            test = hc["test"]
            if isinstance(test, list) and test[0] == "CMD":
                args += ["--health-cmd", json.dumps(test[1:])]
            elif isinstance(test, list) and test[0] == "CMD-SHELL":
                args += ["--health-cmd", test[1]]
            else:
                args += ["--health-cmd", test]
            for key, flag in (("interval", "--health-interval"), ("timeout", "--health-timeout"),
                              ("retries", "--health-retries"), ("start_period", "--health-start-period")):
                if key in hc:
                    args += [flag, str(hc[key])]
        args.append(svc["image"])
        cmd = svc.get("command")
        if cmd:
            args += cmd if isinstance(cmd, list) else cmd.split()
        return args

    def path(self, p):
        return p if os.path.isabs(p) else os.path.normpath(os.path.join(self.project_dir, p))

    def volume_arg(self, service, v):
        if not isinstance(v, str):
            raise ValueError(f"service {service}: long-form volume {v} is not handled")
        parts = v.split(":")
        src = parts[0]
        if src.startswith((".", "/")):
            parts[0] = self.path(src)
        else:
            declared = self.config.get("volumes") or {}
            if src not in declared:
                raise ValueError(f"service {service}: volume {src} is not declared")
            parts[0] = f"{self.project}_{src}"
            if podman("volume", "exists", parts[0], check=False).returncode != 0:
                podman("volume", "create", "--label", f"{PROJECT_LABEL}={self.project}", parts[0])
        return ":".join(parts)

    def up(self, wanted, health_timeout=90):
        """Starts wanted (and dependencies); returns {service: seconds to start}."""
        times = {}
        for name in self.order(wanted):
            for dep, condition in self.depends_on(name).items():
                if condition == "service_healthy":
                    self.wait_healthy(dep, health_timeout)
            t0 = time.time()
            podman(*self.run_args(name), timeout=120)
            self.started.append(name)
            times[name] = time.time() - t0
        return times

    def healthcheck(self, name):
        """Runs the container's HEALTHCHECK now (podman schedules it with
        systemd timers, and no systemd runs here); the exit code, 0 = healthy."""
        return podman("healthcheck", "run", self.container(name), check=False, timeout=60).returncode

    def wait_healthy(self, name, timeout):
        deadline = time.time() + timeout
        while True:
            if self.healthcheck(name) == 0:
                return
            state = self.inspect(name)["State"]
            if not state.get("Running"):
                raise RuntimeError(f"{self.container(name)} is not running (exit {state.get('ExitCode')}):\n"
                                   + self.logs(name)[-3000:])
            if time.time() > deadline:
                raise RuntimeError(f"{self.container(name)} not healthy after {timeout} s:\n" + self.logs(name)[-3000:])
            time.sleep(1)

    def inspect(self, name):
        return json.loads(podman("inspect", self.container(name)).stdout)[0]

    def logs(self, name):
        r = podman("logs", self.container(name), check=False)
        return r.stdout + r.stderr

    def stop(self, name):
        """podman stop: the image's STOPSIGNAL, then SIGKILL after the stop
        timeout (stop_grace_period); returns the seconds it took."""
        t0 = time.time()
        podman("stop", self.container(name), timeout=300)
        return time.time() - t0

    def down(self):
        ids = podman("ps", "-aq", "--filter", f"label={PROJECT_LABEL}={self.project}", check=False).stdout.split()
        if ids:
            podman("rm", "-f", "-t", "0", *ids, check=False)
        vols = podman("volume", "ls", "-q", "--filter", f"label={PROJECT_LABEL}={self.project}",
                      check=False).stdout.split()
        if vols:
            podman("volume", "rm", "-f", *vols, check=False)
