"""deploy/ and docker/ against the built binaries: every GRACE_* variable the
Dockerfiles, compose and the Kubernetes ConfigMaps set is a flag the service
has (its --help), the default ports agree, and each runtime image installs
the shared libraries the binaries load (ldd, dpkg). A service whose binary is
not built is skipped with a message; all missing = ctest SKIP."""

import os
import re
import subprocess
import sys
import unittest

import deploy_common as dc
from structure_test import K8s, apt_packages, parse_dockerfile

BUILT = {s.name: s.built() for s in dc.SERVICES}


def runtime_packages(dockerfile):
    instrs = parse_dockerfile(dockerfile)
    last = max(st for _, _, st in instrs)
    pkgs = set()
    for i, a, st in instrs:
        if i == "RUN" and st == last:
            pkgs |= set(apt_packages(a))
    return pkgs


def ldd_libraries(binary):
    out = subprocess.run(["ldd", binary], capture_output=True, text=True, check=True).stdout
    libs = []
    for line in out.splitlines():
        m = re.search(r"=>\s+(/\S+)", line)
        if m:
            libs.append(m.group(1))
    return libs


_OWNERS = None


def owning_package(path):
    """The Debian package that installed a file, from dpkg's file lists (one
    pass over /var/lib/dpkg/info; `dpkg -S` per library is far slower)."""
    global _OWNERS
    if _OWNERS is None:
        _OWNERS = {}
        info = "/var/lib/dpkg/info"
        for name in os.listdir(info):
            if name.endswith(".list"):
                pkg = name[:-len(".list")].split(":")[0]
                with open(os.path.join(info, name), encoding="utf-8", errors="replace") as f:
                    for line in f:
                        _OWNERS.setdefault(line.rstrip("\n"), pkg)
    real = os.path.realpath(path)
    for candidate in (path, real):
        # Debian bookworm is merged-/usr: /lib and /usr/lib are the same place.
        for p in (candidate, candidate.replace("/usr/lib/", "/lib/", 1), candidate.replace("/lib/", "/usr/lib/", 1)):
            if p in _OWNERS:
                return _OWNERS[p]
    return None


def _dpkg_status():
    """{package: (priority, [dependency names])} of the installed packages."""
    out = {}
    with open("/var/lib/dpkg/status", encoding="utf-8", errors="replace") as f:
        for block in f.read().split("\n\n"):
            fields = {}
            key = None
            for line in block.splitlines():
                if line.startswith((" ", "\t")) and key:
                    fields[key] += " " + line.strip()
                elif ":" in line:
                    key, _, value = line.partition(":")
                    fields[key] = value.strip()
            if "Package" not in fields or "install ok installed" not in fields.get("Status", ""):
                continue
            deps = []
            for field in ("Depends", "Pre-Depends"):
                for dep in fields.get(field, "").split(","):
                    name = dep.split("|")[0].strip().split(" ")[0].split(":")[0]
                    if name:
                        deps.append(name)
            out[fields["Package"]] = (fields.get("Priority", ""), deps)
    return out


STATUS = _dpkg_status()


def dependency_closure(packages):
    """Packages plus everything they depend on, from this host's dpkg database
    (the same Debian release as the images)."""
    seen = set()
    todo = list(packages)
    while todo:
        p = todo.pop()
        if p in seen:
            continue
        seen.add(p)
        todo.extend(STATUS.get(p, ("", []))[1])
    return seen


def required_packages():
    """Priority: required packages, which debian:bookworm-slim contains."""
    return {p for p, (prio, _) in STATUS.items() if prio == "required"}


class FlagsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.help = {name: dc.run_help(path) for name, path in BUILT.items() if path}
        cls.k8s = K8s()
        cls.compose = dc.load_yaml_docs(os.path.join(dc.DEPLOY, "compose.yaml"))[0]["services"]

    def each_built(self):
        for s in dc.SERVICES:
            if not BUILT[s.name]:
                print(f"  skipped {s.name}: {s.build_path} is not built", file=sys.stderr)
                continue
            yield s, self.help[s.name]

    def test_default_ports_match_deploy(self):
        for s, h in self.each_built():
            with self.subTest(service=s.name):
                self.assertEqual(h.default_port("--listen"), s.grpc_port, f"{s.binary} --listen default")
                self.assertEqual(h.default_port("--metrics-listen"), s.metrics_port, f"{s.binary} --metrics-listen default")
                for flag in ("--listen", "--metrics-listen", "--port-file", "--log-level", "--shutdown-grace-ms"):
                    self.assertIn(flag, h.flags, f"{s.binary} --help has no {flag}")

    def test_dockerfile_env_are_flags(self):
        for s, h in self.each_built():
            with self.subTest(service=s.name):
                for instr, args, _ in parse_dockerfile(s.dockerfile):
                    if instr == "ENV":
                        for kv in args.split():
                            key = kv.split("=")[0]
                            self.assertIn(key, h.envs, f"{s.dockerfile}: ENV {key} is no flag of {s.binary}")
                self.assertEqual(os.path.basename(BUILT[s.name]), s.binary)

    def test_compose_environment_are_flags(self):
        for s, h in self.each_built():
            with self.subTest(service=s.name):
                svc = self.compose[s.name]
                for key in svc.get("environment", {}):
                    self.assertIn(key, h.envs, f"compose {s.name}: {key} is no flag of {s.binary}")
                for word in svc.get("command", []) or []:
                    if word.startswith("--"):
                        self.assertIn(word.split("=")[0], h.flags, f"compose {s.name}: {word}")

    def test_k8s_env_are_flags(self):
        for s, h in self.each_built():
            with self.subTest(service=s.name):
                cm = self.k8s.get("ConfigMap", f"{s.k8s_name}-config")
                for key in cm["data"]:
                    self.assertIn(key, h.envs, f"{s.k8s_name}-config: {key} is no flag of {s.binary}")
                d = self.k8s.get("Deployment", s.k8s_name)
                c = d["spec"]["template"]["spec"]["containers"][0]
                for e in c.get("env", []):
                    if e["name"].startswith("GRACE_"):
                        self.assertIn(e["name"], h.envs, f"{s.k8s_name}: env {e['name']} is no flag of {s.binary}")
                for word in c.get("args", []):
                    if word.startswith("--"):
                        self.assertIn(word.split("=")[0], h.flags, f"{s.k8s_name}: arg {word}")

    def test_model_services_take_the_model_path_deploy_sets(self):
        for s, h in self.each_built():
            with self.subTest(service=s.name):
                if s.name in ("gate", "autoencoder"):
                    self.assertEqual(h.flags.get("--model", {}).get("env"), "GRACE_MODEL")

    def test_orchestrator_backend_flags(self):
        if not BUILT["orchestrator"]:
            self.skipTest("grace-orchestrator not built")
        h = self.help["orchestrator"]
        for flag, env in (("--gate", "GRACE_GATE"), ("--llm", "GRACE_LLM"), ("--autoencoder", "GRACE_AUTOENCODER")):
            self.assertEqual(h.flags.get(flag, {}).get("env"), env, f"grace-orchestrator {flag}")

    def test_grace_health_follows_grace_listen(self):
        cli = dc.grace_cli()
        if not cli:
            self.skipTest("tools/grace not built")
        h = dc.run_help(cli, "health")
        self.assertEqual(h.flags.get("--addr", {}).get("env"), "GRACE_LISTEN",
                         "the images' HEALTHCHECK `grace health` reads the address from GRACE_LISTEN")

    def test_runtime_images_install_the_libraries_the_binaries_load(self):
        cli = dc.grace_cli()
        base = required_packages()
        for s, _ in self.each_built():
            with self.subTest(service=s.name):
                installed = dependency_closure(runtime_packages(s.dockerfile) | base)
                binaries = [BUILT[s.name]] + ([cli] if cli else [])
                missing = {}
                for b in binaries:
                    for lib in ldd_libraries(b):
                        pkg = owning_package(lib)
                        self.assertIsNotNone(pkg, f"{b}: no Debian package owns {lib}")
                        if pkg.split(":")[0] not in installed:
                            missing.setdefault(pkg, []).append(os.path.basename(lib))
                self.assertEqual(missing, {}, f"{s.dockerfile}: runtime stage lacks packages for {missing}")


if __name__ == "__main__":
    if not any(BUILT.values()):
        dc.skip("no service binary is built in " + dc.BINARY_DIR + " (" +
                ", ".join(s.build_path for s in dc.SERVICES) + ")")
    unittest.main(verbosity=2)
