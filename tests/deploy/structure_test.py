"""Structural checks of what deploy/ and docker/ ship, without running Docker
or Kubernetes (neither runs on the build machines): every Deployment has
probes, resources and a matching headless Service, names and ports agree
across the Kubernetes base, compose, the Prometheus configs and the
Dockerfiles, every path a Dockerfile copies exists and is in the build
context, and the dashboard is well formed."""

import fnmatch
import json
import os
import re
import unittest

import deploy_common as dc

K8S = os.path.join(dc.DEPLOY, "k8s")


def parse_dockerfile(path):
    """[(instruction, args, stage_index)] with line continuations joined."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    text = re.sub(r"\\\n", " ", text)
    out = []
    stage = -1
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        instr, _, args = line.partition(" ")
        instr = instr.upper()
        if instr == "FROM":
            stage += 1
        out.append((instr, args.strip(), stage))
    return out


def apt_packages(run_args):
    m = re.search(r"apt-get install ([^&]*)", run_args)
    if not m:
        return []
    return [w for w in m.group(1).split() if not w.startswith("-")]


def ci_packages():
    with open(os.path.join(dc.SOURCE_DIR, ".ci", "packages.txt"), encoding="utf-8") as f:
        return {line.strip() for line in f if line.strip() and not line.startswith("#")}


def dockerignore_allows(path):
    """Docker's rule: the last matching pattern decides; '!' re-includes."""
    with open(os.path.join(dc.SOURCE_DIR, ".dockerignore"), encoding="utf-8") as f:
        patterns = [p.strip() for p in f if p.strip() and not p.startswith("#")]
    included = True
    path = path.strip("/")
    for p in patterns:
        negate = p.startswith("!")
        pat = p[1:] if negate else p
        pat = pat.strip("/")
        # A directory pattern also covers what is inside it.
        hit = fnmatch.fnmatch(path, pat) or fnmatch.fnmatch(path, pat + "/*") or pat == "**"
        if pat.startswith("**/"):
            hit = hit or fnmatch.fnmatch(path, pat[3:]) or any(
                fnmatch.fnmatch(part, pat[3:]) for part in path.split("/"))
        if hit:
            included = negate
    return included


class K8s:
    """The kustomize base, loaded once."""

    def __init__(self):
        kust = dc.load_yaml_docs(os.path.join(K8S, "kustomization.yaml"))[0]
        self.kustomization = kust
        self.namespace = kust.get("namespace")
        self.objects = []
        for res in kust["resources"]:
            for doc in dc.load_yaml_docs(os.path.join(K8S, res)):
                doc["_file"] = res
                self.objects.append(doc)

    def of_kind(self, kind):
        return [o for o in self.objects if o["kind"] == kind]

    def get(self, kind, name):
        for o in self.of_kind(kind):
            if o["metadata"]["name"] == name:
                return o
        return None


def labels_match(selector, labels):
    return bool(selector) and all(labels.get(k) == v for k, v in selector.items())


class KubernetesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.k8s = K8s()

    def test_resources_listed_exist_and_parse(self):
        for res in self.k8s.kustomization["resources"]:
            self.assertTrue(os.path.isfile(os.path.join(K8S, res)), res)
        files = {f for f in os.listdir(K8S) if f.endswith(".yaml") and f != "kustomization.yaml"}
        self.assertEqual(files, set(self.k8s.kustomization["resources"]),
                         "every manifest in deploy/k8s is part of the base")
        for o in self.k8s.objects:
            self.assertIn("apiVersion", o, o["_file"])
            self.assertIn("name", o["metadata"], o["_file"])

    def test_kustomize_images_cover_the_services(self):
        names = {i["name"] for i in self.k8s.kustomization["images"]}
        for s in dc.SERVICES:
            self.assertIn(s.k8s_name, names)

    def test_every_deployment_has_probes_resources_security_and_a_service(self):
        for d in self.k8s.of_kind("Deployment"):
            name = d["metadata"]["name"]
            with self.subTest(deployment=name):
                spec = d["spec"]
                pod_labels = spec["template"]["metadata"]["labels"]
                self.assertTrue(labels_match(spec["selector"]["matchLabels"], pod_labels),
                                f"{name}: selector {spec['selector']['matchLabels']} does not select its pods")
                pod = spec["template"]["spec"]
                self.assertTrue(pod.get("securityContext", {}).get("runAsNonRoot"), f"{name}: runAsNonRoot")
                for c in pod["containers"]:
                    for probe in ("readinessProbe", "livenessProbe"):
                        self.assertIn(probe, c, f"{name}/{c['name']}: no {probe}")
                    req = c.get("resources", {}).get("requests", {})
                    self.assertIn("cpu", req, f"{name}: no cpu request")
                    self.assertIn("memory", req, f"{name}: no memory request")
                    self.assertIn("memory", c["resources"].get("limits", {}), f"{name}: no memory limit")
                    self.assertFalse(c.get("securityContext", {}).get("allowPrivilegeEscalation", True),
                                     f"{name}: allowPrivilegeEscalation")
                services = [s for s in self.k8s.of_kind("Service") if labels_match(s["spec"].get("selector"), pod_labels)]
                self.assertEqual(len(services), 1, f"{name}: exactly one Service selects its pods")
                svc = services[0]
                self.assertEqual(svc["metadata"]["name"], name, "the Service is named after its Deployment")
                container_ports = {p["name"]: p["containerPort"] for c in pod["containers"] for p in c.get("ports", [])}
                for port in svc["spec"]["ports"]:
                    target = port.get("targetPort", port["port"])
                    if isinstance(target, str):
                        self.assertIn(target, container_ports, f"{name}: Service targetPort {target}")
                        self.assertEqual(port["port"], container_ports[target], f"{name}: Service port {port}")
                    else:
                        self.assertIn(target, container_ports.values(), f"{name}: Service targetPort {target}")

    def test_grace_services(self):
        for s in dc.SERVICES:
            with self.subTest(service=s.name):
                d = self.k8s.get("Deployment", s.k8s_name)
                self.assertIsNotNone(d, f"Deployment {s.k8s_name}")
                pod = d["spec"]["template"]["spec"]
                (c,) = pod["containers"]
                self.assertEqual(c["image"], s.k8s_name)
                ports = {p["name"]: p["containerPort"] for p in c["ports"]}
                self.assertEqual(ports, {"grpc": s.grpc_port, "metrics": s.metrics_port})
                for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
                    self.assertEqual(c[probe].get("grpc", {}).get("port"), s.grpc_port,
                                     f"{probe} must be a native gRPC health probe on the gRPC port")
                self.assertEqual(pod["securityContext"]["runAsUser"], 10001, "the images' user")
                ann = d["spec"]["template"]["metadata"].get("annotations", {})
                self.assertEqual(ann.get("prometheus.io/port"), str(s.metrics_port))
                # Drain budget: preStop sleep + GRACE_SHUTDOWN_GRACE_MS fit the grace period.
                cm = self.k8s.get("ConfigMap", f"{s.k8s_name}-config")
                self.assertIsNotNone(cm, f"ConfigMap {s.k8s_name}-config")
                refs = [e["configMapRef"]["name"] for e in c.get("envFrom", []) if "configMapRef" in e]
                self.assertIn(cm["metadata"]["name"], refs)
                grace_ms = int(cm["data"].get("GRACE_SHUTDOWN_GRACE_MS", "10000"))
                pre_stop = int(c["lifecycle"]["preStop"]["exec"]["command"][-1])
                self.assertLess(pre_stop + grace_ms / 1000, pod["terminationGracePeriodSeconds"])
                for key in cm["data"]:
                    self.assertTrue(key.startswith("GRACE_"), f"{cm['metadata']['name']}: {key}")
                svc = self.k8s.get("Service", s.k8s_name)
                self.assertEqual(svc["spec"].get("clusterIP"), "None",
                                 f"{s.k8s_name}: headless, so dns:/// round_robin sees every pod")
                hpa = self.k8s.get("HorizontalPodAutoscaler", s.k8s_name)
                self.assertIsNotNone(hpa, f"HPA {s.k8s_name}")
                self.assertEqual(hpa["spec"]["scaleTargetRef"], {"apiVersion": "apps/v1", "kind": "Deployment",
                                                                 "name": s.k8s_name})
                self.assertLessEqual(hpa["spec"]["minReplicas"], hpa["spec"]["maxReplicas"])
                pdb = self.k8s.get("PodDisruptionBudget", s.k8s_name)
                self.assertIsNotNone(pdb, f"PDB {s.k8s_name}")
                self.assertTrue(labels_match(pdb["spec"]["selector"]["matchLabels"],
                                             d["spec"]["template"]["metadata"]["labels"]))
                if "maxUnavailable" not in pdb["spec"]:
                    self.assertLess(pdb["spec"]["minAvailable"], hpa["spec"]["minReplicas"],
                                    "a PDB must allow one disruption at the minimum replica count")

    def test_volumes_and_env_refer_to_objects_in_the_base(self):
        for d in self.k8s.of_kind("Deployment"):
            pod = d["spec"]["template"]["spec"]
            vols = {v["name"]: v for v in pod.get("volumes", [])}
            for v in vols.values():
                if "persistentVolumeClaim" in v:
                    self.assertIsNotNone(self.k8s.get("PersistentVolumeClaim", v["persistentVolumeClaim"]["claimName"]))
                if "secret" in v:
                    self.assertIsNotNone(self.k8s.get("Secret", v["secret"]["secretName"]))
                if "configMap" in v:
                    self.assertIsNotNone(self.k8s.get("ConfigMap", v["configMap"]["name"]))
            for c in pod["containers"]:
                for m in c.get("volumeMounts", []):
                    self.assertIn(m["name"], vols, f"{d['metadata']['name']}: mount {m['name']}")
                for e in c.get("envFrom", []):
                    if "configMapRef" in e:
                        self.assertIsNotNone(self.k8s.get("ConfigMap", e["configMapRef"]["name"]))

    def test_orchestrator_targets_name_headless_services_and_their_ports(self):
        cm = self.k8s.get("ConfigMap", "grace-orchestrator-config")["data"]
        for s in dc.SERVICES[1:]:
            target = cm[s.target_flag]
            self.assertTrue(target.startswith("dns:///"), f"{s.target_flag}={target}: dns:/// for round_robin")
            host = dc.host_of(target)
            svc_name, ns = host.split(".")[0], host.split(".")[1]
            self.assertEqual(svc_name, s.k8s_name)
            self.assertEqual(ns, self.k8s.namespace, f"{target}: the base's namespace")
            svc = self.k8s.get("Service", svc_name)
            grpc = [p["port"] for p in svc["spec"]["ports"] if p["name"] == "grpc"]
            self.assertEqual([dc.port_of(target)], grpc, target)

    def test_llm_shares_the_redis_cache(self):
        l2 = self.k8s.get("ConfigMap", "grace-llm-config")["data"]["GRACE_CACHE_L2"]
        m = re.fullmatch(r"redis://([\w-]+):(\d+)", l2)
        self.assertIsNotNone(m, l2)
        svc = self.k8s.get("Service", m.group(1))
        self.assertIsNotNone(svc, f"Service {m.group(1)}")
        self.assertIn(int(m.group(2)), [p["port"] for p in svc["spec"]["ports"]])
        self.assertIsNotNone(self.k8s.get("Deployment", m.group(1)))
        llm = self.k8s.get("Deployment", "grace-llm")["spec"]["template"]["spec"]
        key_file = {e["name"]: e["value"] for e in llm["containers"][0].get("env", [])}["GRACE_API_KEY_FILE"]
        mounts = {m["mountPath"]: m["name"] for m in llm["containers"][0]["volumeMounts"]}
        self.assertIn(os.path.dirname(key_file), mounts)
        secret_vol = {v["name"]: v for v in llm["volumes"]}[mounts[os.path.dirname(key_file)]]
        secret = self.k8s.get("Secret", secret_vol["secret"]["secretName"])
        self.assertIn(os.path.basename(key_file), secret.get("stringData", {}) | secret.get("data", {}))


class ComposeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.compose = dc.load_yaml_docs(os.path.join(dc.DEPLOY, "compose.yaml"))[0]
        cls.services = cls.compose["services"]

    def test_services_present(self):
        for name in [s.name for s in dc.SERVICES] + ["redis", "prometheus"]:
            self.assertIn(name, self.services)

    def test_builds_use_the_dockerfiles_from_the_repo_root(self):
        for s in dc.SERVICES:
            b = self.services[s.name]["build"]
            self.assertEqual(os.path.realpath(os.path.join(dc.DEPLOY, b["context"])), os.path.realpath(dc.SOURCE_DIR))
            self.assertEqual(os.path.join(dc.SOURCE_DIR, b["dockerfile"]), s.dockerfile)
            self.assertTrue(os.path.isfile(s.dockerfile))

    def test_bind_mounts_exist(self):
        for name, svc in self.services.items():
            for v in svc.get("volumes", []):
                src = v.split(":")[0]
                if src.startswith("${") or not (src.startswith(".") or src.startswith("/")):
                    continue  # operator-provided (models dir) or a named volume
                self.assertTrue(os.path.exists(os.path.join(dc.DEPLOY, src)), f"{name}: {v}")
                if src.startswith("."):
                    self.assertIn(src.split("/")[1], os.listdir(dc.DEPLOY))

    def test_orchestrator_targets_and_depends_on(self):
        orch = self.services["orchestrator"]
        for s in dc.SERVICES[1:]:
            target = orch["environment"][s.target_flag]
            self.assertEqual(dc.host_of(target), s.name, target)
            self.assertEqual(dc.port_of(target), s.grpc_port, target)
            self.assertIn(str(s.grpc_port), self.services[s.name]["expose"])
            self.assertEqual(orch["depends_on"][s.name]["condition"], "service_healthy")
        self.assertIn(str(dc.BY_NAME["orchestrator"].grpc_port), orch["ports"][0])
        l2 = self.services["llm"]["environment"]["GRACE_CACHE_L2"]
        self.assertEqual(l2, "redis://redis:6379")

    def test_prometheus_mounts_the_shipped_config(self):
        vols = self.services["prometheus"]["volumes"]
        self.assertIn("./prometheus/prometheus.yml:/etc/prometheus/prometheus.yml:ro", vols)
        self.assertIn("./prometheus/alerts.yml:/etc/prometheus/alerts.yml:ro", vols)


class DockerfileTest(unittest.TestCase):
    def test_dockerfiles(self):
        allowed = ci_packages()
        for s in dc.SERVICES:
            with self.subTest(service=s.name):
                instrs = parse_dockerfile(s.dockerfile)
                froms = [a for i, a, _ in instrs if i == "FROM"]
                self.assertGreaterEqual(len(froms), 2, "multi-stage")
                self.assertEqual(froms[0], "debian:bookworm AS build")
                self.assertEqual(froms[-1], "debian:bookworm-slim")
                last = len(froms) - 1
                for instr, args, stage in instrs:
                    if instr == "COPY" and "--from=" not in args:
                        for src in args.split()[:-1]:
                            self.assertTrue(os.path.exists(os.path.join(dc.SOURCE_DIR, src)),
                                            f"{s.dockerfile}: COPY source {src} does not exist")
                            self.assertTrue(dockerignore_allows(src), f"{src} is excluded by .dockerignore")
                    if instr == "COPY" and "--from=build" in args:
                        src = args.split()[1]
                        self.assertTrue(src.startswith("/src/build/"), src)
                        self.assertIn(src[len("/src/build/"):], (s.build_path, dc.GRACE_CLI))
                    if instr == "RUN" and stage == 0:
                        pkgs = apt_packages(args)
                        if pkgs:
                            self.assertLessEqual(set(pkgs), allowed,
                                                 f"build-stage packages missing from .ci/packages.txt: "
                                                 f"{set(pkgs) - allowed}")
                        if "cmake --build" in args:
                            targets = re.search(r"--target ([\w\- ]+?)(?:&&|$)", args).group(1).split()
                            self.assertEqual(set(targets), {x.binary for x in dc.SERVICES} | {"grace"},
                                             "the shared build stage builds every service and the CLI")
                            self.assertIn("-DGRACE_TESTS=OFF", args)
                final = [(i, a) for i, a, st in instrs if st == last]
                kinds = dict(final)
                self.assertIn("USER", kinds)
                self.assertNotIn(kinds["USER"].split(":")[0], ("0", "root"))
                self.assertEqual(json.loads(kinds["ENTRYPOINT"]), [f"/usr/local/bin/{s.binary}"])
                hc = kinds["HEALTHCHECK"]
                self.assertEqual(json.loads(hc[hc.index("CMD") + 3:].strip())[:2], ["grace", "health"])
                self.assertEqual(sorted(int(p) for p in kinds["EXPOSE"].split()), sorted([s.grpc_port, s.metrics_port]))
                env = dict(kv.split("=", 1) for kv in kinds["ENV"].split())
                self.assertEqual(dc.port_of(env["GRACE_LISTEN"]), s.grpc_port)
                self.assertEqual(dc.port_of(env["GRACE_METRICS_LISTEN"]), s.metrics_port)
                copied = {a.split()[-1] for i, a in final if i == "COPY"}
                self.assertEqual(copied, {f"/usr/local/bin/{s.binary}", "/usr/local/bin/grace"})

    def test_build_stage_is_shared(self):
        """Byte for byte the same build stage in the four Dockerfiles, so the
        layer cache compiles the project once for all images."""
        stages = {}
        for s in dc.SERVICES:
            stages[s.name] = [(i, a) for i, a, st in parse_dockerfile(s.dockerfile) if st == 0]
        first = dc.SERVICES[0].name
        for name, stage in stages.items():
            self.assertEqual(stage, stages[first], f"docker/{name}.Dockerfile's build stage differs from {first}'s")

    def test_dockerignore_keeps_build_trees_out(self):
        for path in ("build", "build-ops/services/gate/grace-gate", ".git", "tests/deploy"):
            self.assertFalse(dockerignore_allows(path), path)
        self.assertTrue(dockerignore_allows("common/rpc/server.cc"))


class PrometheusConfigTest(unittest.TestCase):
    def jobs(self, file):
        cfg = dc.load_yaml_docs(os.path.join(dc.DEPLOY, "prometheus", file))[0]
        for rf in cfg["rule_files"]:
            self.assertTrue(os.path.isfile(os.path.join(dc.DEPLOY, "prometheus", rf)), rf)
        return {j["job_name"]: j for j in cfg["scrape_configs"]}

    def test_compose_config_scrapes_the_compose_services(self):
        jobs = self.jobs("prometheus.yml")
        for s in dc.SERVICES:
            self.assertEqual(jobs[s.k8s_name]["static_configs"][0]["targets"], [f"{s.name}:{s.metrics_port}"])

    def test_k8s_config_scrapes_every_pod_of_the_headless_services(self):
        jobs = self.jobs("prometheus-k8s.yml")
        ns = K8s().namespace
        for s in dc.SERVICES:
            sd = jobs[s.k8s_name]["dns_sd_configs"][0]
            self.assertEqual(sd["names"], [f"{s.k8s_name}.{ns}.svc.cluster.local"])
            self.assertEqual(sd["port"], s.metrics_port)

    def test_every_alert_has_a_rule_test(self):
        rules = dc.load_yaml_docs(os.path.join(dc.DEPLOY, "prometheus", "alerts.yml"))[0]
        alerts = {r["alert"] for g in rules["groups"] for r in g["rules"] if "alert" in r}
        tests = dc.load_yaml_docs(os.path.join(dc.DEPLOY, "prometheus", "alerts_test.yml"))[0]
        firing = {c["alertname"] for t in tests["tests"] for c in t.get("alert_rule_test", []) if c["exp_alerts"]}
        quiet = {c["alertname"] for t in tests["tests"] for c in t.get("alert_rule_test", []) if not c["exp_alerts"]}
        self.assertEqual(alerts, firing, "a firing case per alert")
        self.assertEqual(alerts, quiet, "a quiet case per alert")


class DashboardTest(unittest.TestCase):
    def test_dashboard_is_well_formed(self):
        path = os.path.join(dc.DEPLOY, "grafana", "dashboards", "grace.json")
        with open(path, encoding="utf-8") as f:
            dash = json.load(f)
        ids = [p["id"] for p in dash["panels"]]
        self.assertEqual(len(ids), len(set(ids)), "unique panel ids")
        titles = " | ".join(p["title"] for p in dash["panels"])
        for needed in ("Requests", "Errors", "p50", "p99", "Routes", "Uncertain share", "cache hit ratio",
                       "LLM backend latency", "LLM backend requests"):
            self.assertIn(needed.lower(), titles.lower())
        for p in dash["panels"]:
            if p["type"] == "row":
                continue
            self.assertTrue(p["targets"], p["title"])
            for t in p["targets"]:
                self.assertTrue(t["expr"].strip(), p["title"])
                self.assertEqual(t["expr"].count("("), t["expr"].count(")"), t["expr"])


if __name__ == "__main__":
    unittest.main(verbosity=2)
