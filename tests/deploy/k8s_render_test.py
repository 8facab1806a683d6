"""`kubectl kustomize deploy/k8s` renders, and the rendered objects (what
`kubectl apply -k` would send) hold together: every Deployment has probes,
resources, a non-root security context and a read-only root file system with
its writable paths mounted; every Service and PodDisruptionBudget selects the
pods of a Deployment in the same namespace and its ports exist; every HPA
targets an existing Deployment whose containers request CPU; every ConfigMap,
Secret and PVC a pod refers to is rendered; the images carry the base's tags;
and the ConfigMap keys and env names are GRACE_* variables of the service's
flags (its --help; services not built are skipped with a message).

Offline, no cluster: kustomize runs inside kubectl. Any kubectl works (Debian's
kubernetes-client 1.20, or a newer one); GRACE_KUBECTL picks one. Skips
(exit 77) when none is installed."""

import os
import shutil
import subprocess
import sys
import unittest

import yaml

import deploy_common as dc
from structure_test import K8S, labels_match

KUBECTL = os.environ.get("GRACE_KUBECTL") or shutil.which("kubectl")
# Containers whose root file system must stay writable (none today: every
# image writes only to /tmp, and Redis to /data, both mounted volumes).
WRITABLE_ROOT = set()
# Paths a container writes to, which must be mounted volumes when its root is read-only.
WRITES = {"redis": ["/data"]}
GRACE_WRITES = ["/tmp"]


K8S_TLS = K8S.rstrip("/") + "-tls"


def render(root=K8S):
    r = subprocess.run([KUBECTL, "kustomize", root], capture_output=True, text=True, timeout=120)
    return r.returncode, r.stdout, r.stderr


class RenderedTest(unittest.TestCase):
    ROOT = K8S
    # Secrets the operator (or cert-manager) makes, which the rendering refers to but does not hold.
    EXTERNAL_SECRETS = set()

    @classmethod
    def setUpClass(cls):
        rc, out, err = render(cls.ROOT)
        if rc != 0:
            raise AssertionError(f"kubectl kustomize {cls.ROOT} failed (exit {rc}): {err}")
        cls.objects = [d for d in yaml.safe_load_all(out) if d]
        cls.kustomization = dc.load_yaml_docs(os.path.join(K8S, "kustomization.yaml"))[0]
        cls.namespace = cls.kustomization["namespace"]

    def of_kind(self, kind):
        return [o for o in self.objects if o["kind"] == kind]

    def get(self, kind, name, namespace=None):
        for o in self.of_kind(kind):
            if o["metadata"]["name"] == name and o["metadata"].get("namespace") == (namespace or self.namespace):
                return o
        return None

    def pods(self):
        """(deployment, namespace, pod labels, pod spec) of every Deployment."""
        for d in self.of_kind("Deployment"):
            t = d["spec"]["template"]
            yield d, d["metadata"].get("namespace"), t["metadata"]["labels"], t["spec"]

    def test_renders_every_manifest_in_the_namespace(self):
        kinds = {o["kind"] for o in self.objects}
        for kind in ("Namespace", "ConfigMap", "Secret", "PersistentVolumeClaim", "Deployment", "Service",
                     "HorizontalPodAutoscaler", "PodDisruptionBudget"):
            self.assertIn(kind, kinds)
        for o in self.objects:
            name = f"{o['kind']}/{o['metadata']['name']}"
            if o["kind"] == "Namespace":
                self.assertEqual(o["metadata"]["name"], self.namespace)
                continue
            self.assertEqual(o["metadata"].get("namespace"), self.namespace, name)
            self.assertEqual(o["metadata"].get("labels", {}).get("app.kubernetes.io/part-of"), "grace", name)

    def test_images_carry_the_base_tags(self):
        tags = {i["name"]: i["newTag"] for i in self.kustomization["images"]}
        for s in dc.SERVICES:
            (c,) = self.get("Deployment", s.k8s_name)["spec"]["template"]["spec"]["containers"]
            self.assertEqual(c["image"], f"{s.k8s_name}:{tags[s.k8s_name]}")

    def test_deployments_probes_resources_security(self):
        for d, _, _, pod in self.pods():
            name = d["metadata"]["name"]
            psc = pod.get("securityContext", {})
            with self.subTest(deployment=name):
                self.assertTrue(psc.get("runAsNonRoot"), f"{name}: runAsNonRoot")
                self.assertNotEqual(psc.get("runAsUser", 0), 0, f"{name}: runAsUser")
                mounted = {}
                for c in pod["containers"]:
                    for m in c.get("volumeMounts", []):
                        mounted[m["mountPath"]] = m
                for c in pod["containers"]:
                    cname = f"{name}/{c['name']}"
                    self.assertIn("readinessProbe", c, cname)
                    self.assertIn("livenessProbe", c, cname)
                    res = c.get("resources", {})
                    self.assertTrue({"cpu", "memory"} <= set(res.get("requests", {})), f"{cname}: requests")
                    self.assertIn("memory", res.get("limits", {}), f"{cname}: memory limit")
                    sc = c.get("securityContext", {})
                    self.assertIs(sc.get("allowPrivilegeEscalation"), False, f"{cname}: allowPrivilegeEscalation")
                    self.assertEqual(sc.get("capabilities", {}).get("drop"), ["ALL"], f"{cname}: drop ALL")
                    if c["name"] in WRITABLE_ROOT:
                        continue
                    self.assertIs(sc.get("readOnlyRootFilesystem"), True, f"{cname}: readOnlyRootFilesystem")
                    grace = name in {s.k8s_name for s in dc.SERVICES}
                    for path in GRACE_WRITES if grace else WRITES.get(c["name"], []):
                        self.assertIn(path, mounted, f"{cname}: writes {path}, which must be a volume")
                        self.assertFalse(mounted[path].get("readOnly"), f"{cname}: {path} mounted read-only")
                if name in {s.k8s_name for s in dc.SERVICES}:
                    (c,) = pod["containers"]
                    self.assertIn("startupProbe", c, f"{name}: startupProbe (the model loads first)")

    def test_services_and_pdbs_select_existing_pods(self):
        for kind in ("Service", "PodDisruptionBudget"):
            for o in self.of_kind(kind):
                name = f"{kind}/{o['metadata']['name']}"
                sel = o["spec"]["selector"] if kind == "Service" else o["spec"]["selector"]["matchLabels"]
                with self.subTest(object=name):
                    hits = [(d, pod) for d, ns, labels, pod in self.pods()
                            if ns == o["metadata"].get("namespace") and labels_match(sel, labels)]
                    self.assertEqual(len(hits), 1, f"{name}: selector {sel} selects the pods of one Deployment")
                    if kind == "Service":
                        _, pod = hits[0]
                        ports = {p["name"]: p["containerPort"] for c in pod["containers"] for p in c.get("ports", [])}
                        for p in o["spec"]["ports"]:
                            target = p.get("targetPort", p["port"])
                            ok = target in ports if isinstance(target, str) else target in ports.values()
                            self.assertTrue(ok, f"{name}: targetPort {target} is no container port ({ports})")

    def test_deployment_selectors_match_their_pods(self):
        for d, _, labels, _ in self.pods():
            self.assertTrue(labels_match(d["spec"]["selector"]["matchLabels"], labels), d["metadata"]["name"])

    def test_hpa_targets_exist_and_request_cpu(self):
        hpas = self.of_kind("HorizontalPodAutoscaler")
        self.assertEqual({h["metadata"]["name"] for h in hpas}, {s.k8s_name for s in dc.SERVICES})
        for h in hpas:
            ref = h["spec"]["scaleTargetRef"]
            with self.subTest(hpa=h["metadata"]["name"]):
                self.assertEqual((ref["apiVersion"], ref["kind"]), ("apps/v1", "Deployment"))
                target = self.get("Deployment", ref["name"], h["metadata"].get("namespace"))
                self.assertIsNotNone(target, f"HPA {h['metadata']['name']}: no Deployment {ref['name']}")
                self.assertLessEqual(h["spec"]["minReplicas"], h["spec"]["maxReplicas"])
                if any(m.get("resource", {}).get("name") == "cpu" for m in h["spec"].get("metrics", [])):
                    for c in target["spec"]["template"]["spec"]["containers"]:
                        self.assertIn("cpu", c["resources"]["requests"],
                                      f"{ref['name']}/{c['name']}: CPU utilization needs a CPU request")

    def test_references_are_rendered(self):
        for d, ns, _, pod in self.pods():
            name = d["metadata"]["name"]
            for v in pod.get("volumes", []):
                if "persistentVolumeClaim" in v:
                    self.assertIsNotNone(self.get("PersistentVolumeClaim", v["persistentVolumeClaim"]["claimName"], ns),
                                         f"{name}: PVC")
                if "secret" in v and v["secret"]["secretName"] not in self.EXTERNAL_SECRETS:
                    self.assertIsNotNone(self.get("Secret", v["secret"]["secretName"], ns), f"{name}: Secret")
                if "configMap" in v:
                    self.assertIsNotNone(self.get("ConfigMap", v["configMap"]["name"], ns), f"{name}: ConfigMap")
            for c in pod["containers"]:
                for e in c.get("envFrom", []):
                    if "configMapRef" in e:
                        self.assertIsNotNone(self.get("ConfigMap", e["configMapRef"]["name"], ns),
                                             f"{name}: envFrom {e['configMapRef']['name']}")

    # Only the orchestrator reaches the backends' gRPC ports, only Prometheus the metrics ports.

    def test_backends_take_grpc_from_the_orchestrator_only(self):
        policies = {p["metadata"]["name"]: p for p in self.of_kind("NetworkPolicy")}
        self.assertIn("grace-default-deny", policies)
        backends = policies["grace-backends"]["spec"]["ingress"]
        grpc_rules = [r for r in backends if any(p["port"] == "grpc" for p in r["ports"])]
        self.assertEqual([r["from"] for r in grpc_rules],
                         [[{"podSelector": {"matchLabels": {"app.kubernetes.io/name": "grace-orchestrator"}}}]])
        for name in ("grace-backends", "grace-orchestrator"):
            for r in policies[name]["spec"]["ingress"]:
                if any(p["port"] == "metrics" for p in r["ports"]):
                    self.assertEqual(r["from"][0]["podSelector"]["matchLabels"],
                                     {"app.kubernetes.io/name": "prometheus"}, name)

    def test_configmap_keys_are_flags(self):
        built = [s for s in dc.SERVICES if s.built()]
        for s in dc.SERVICES:
            if s not in built:
                print(f"  skipped {s.name}: {s.build_path} is not built", file=sys.stderr)
        if not built:
            self.skipTest("no service binary built")
        for s in built:
            envs = dc.run_help(s.built()).envs
            d = self.get("Deployment", s.k8s_name)
            (c,) = d["spec"]["template"]["spec"]["containers"]
            with self.subTest(service=s.name):
                refs = [e["configMapRef"]["name"] for e in c.get("envFrom", []) if "configMapRef" in e]
                self.assertTrue(refs, f"{s.k8s_name}: no envFrom ConfigMap")
                for ref in refs:
                    for key in self.get("ConfigMap", ref)["data"]:
                        self.assertIn(key, envs, f"ConfigMap {ref}: {key} is no GRACE_* flag of {s.binary}")
                for e in c.get("env", []):
                    self.assertIn(e["name"], envs, f"{s.k8s_name}: env {e['name']} is no flag of {s.binary}")


class TlsRenderedTest(RenderedTest):
    """deploy/k8s-tls: the same checks, plus mTLS wiring and probes that speak TLS."""
    ROOT = K8S_TLS
    EXTERNAL_SECRETS = {f"{s.k8s_name}-tls" for s in dc.SERVICES} | {"grace-auth-tokens", "grace-probe-client-tls"}

    def test_every_service_serves_mtls_with_tokens_and_tls_probes(self):
        for s in dc.SERVICES:
            (c,) = self.get("Deployment", s.k8s_name)["spec"]["template"]["spec"]["containers"]
            env = {e["name"]: e.get("value") for e in c.get("env", [])}
            with self.subTest(service=s.name):
                for key in ("GRACE_TLS_CERT", "GRACE_TLS_KEY", "GRACE_TLS_CLIENT_CA", "GRACE_AUTH_TOKENS"):
                    self.assertIn(key, env)
                if s.name == "orchestrator":
                    for key in ("GRACE_TLS_CA", "GRACE_TLS_CLIENT_CERT", "GRACE_TLS_CLIENT_KEY"):
                        self.assertIn(key, env)
                for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
                    self.assertNotIn("grpc", c[probe], f"{probe}: the kubelet's gRPC probe has no TLS")
                    command = c[probe]["exec"]["command"]
                    self.assertEqual(command[:2], ["grace", "health"])
                    self.assertIn("--tls-ca", command)
                    self.assertIn("--tls-client-cert", command)


if __name__ == "__main__":
    if not KUBECTL:
        dc.skip("kubectl is not installed (apt-get install kubernetes-client, or bash scripts/containers.sh tools)")
    print(f"kubectl: {KUBECTL}", flush=True)
    unittest.main(verbosity=2)
