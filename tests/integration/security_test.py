#!/usr/bin/python3
"""The secure stack from the outside, with a third-party client.

`grace up --tls` starts the four services (mutual TLS on every hop, bearer
tokens from a table); this script calls them with plain grpcio
(grpc.ssl_channel_credentials + call credentials) and checks who gets
through with which status, that a server certificate replaced on disk is
served to new connections without a failed call of a running `grace batch`,
and that no token appears in any log line or /metrics page of the run.
Certificates come from `grace certs` and, for the rotation and the foreign
CA, from python3-cryptography in this script.

Environment: GRACE_BINARY_DIR (the build directory). Exit 77 = skipped.
"""
import csv
import datetime
import hashlib
import json
import os
import shutil
import socket
import ssl
import subprocess
import sys
import threading
import time
import urllib.request

import grpc

BUILD = os.environ.get("GRACE_BINARY_DIR", "")
sys.path.insert(0, os.path.join(BUILD, "tests/integration/python"))

from grace.v1 import gate_pb2, orchestrator_pb2, types_pb2  # noqa: E402

GRACE = os.path.join(BUILD, "tools/grace")
WORK = os.path.join(BUILD, "tests/integration/security")
FAILURES = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what, flush=True)
    if not condition:
        FAILURES.append(what)


def run(args, log, env=None, check_rc=True):
    with open(log, "w") as out:
        rc = subprocess.call([GRACE] + args, stdout=out, stderr=subprocess.STDOUT, env=env)
    if check_rc and rc != 0:
        with open(log) as f:
            sys.exit("grace %s failed (exit %d):\n%s" % (" ".join(args), rc, f.read()[-3000:]))
    return rc


def read(path):
    with open(path, "rb") as f:
        return f.read()


def method(channel, path, request_cls, response_cls):
    return channel.unary_unary(path, request_serializer=request_cls.SerializeToString,
                               response_deserializer=response_cls.FromString)


def call_code(fn, request, metadata=None):
    try:
        fn(request, timeout=5, metadata=metadata)
        return grpc.StatusCode.OK
    except grpc.RpcError as e:
        return e.code()


def tls_channel(address, ca, cert=None, key=None, token=None):
    creds = grpc.ssl_channel_credentials(read(ca), read(key) if key else None, read(cert) if cert else None)
    if token is not None:
        creds = grpc.composite_channel_credentials(creds, grpc.access_token_call_credentials(token))
    return grpc.secure_channel(address, creds)


def first_scene(annotations):
    """The first scene of an own-format CSV as a grace.v1.Scene."""
    with open(annotations, newline="") as f:
        rows = csv.reader(f)
        header = next(rows)
        row = next(rows)
    start = header.index("dataset_kind") + 1
    features = [float(v) for v in row[start:start + 29]]
    robot_name = row[header.index("robot")]
    robot = types_pb2.Robot.Value("ROBOT_" + robot_name.upper()) if robot_name else 0
    return types_pb2.Scene(scene_id=row[0], robot=robot, features=features)


def issue_server_cert(certs, service, out_cert, out_key):
    """A new certificate for `service`, signed by the stack's CA, with the
    same names and key as the one grace certs made."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID
    import ipaddress

    ca_cert = x509.load_pem_x509_certificate(read(os.path.join(certs, "ca.crt")))
    ca_key = serialization.load_pem_private_key(read(os.path.join(certs, "ca.key")), password=None)
    old = x509.load_pem_x509_certificate(read(os.path.join(certs, service + ".crt")))
    sans = old.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    # Renewed on the service's own key: only the certificate file changes.
    # gRPC's file watcher reads key and certificate atomically only when they
    # are updated atomically (grpcpp/security/tls_certificate_provider.h); a
    # new key in a second file leaves a moment in which it can read the new
    # key with the old certificate, and the server then refuses every
    # handshake until the next refresh ("Handshaker factory creation failed",
    # seen when the test ran slowly under ASan). A new key needs a directory
    # swap, which is not what this test is about.
    key = serialization.load_pem_private_key(read(out_key), password=None)
    now = datetime.datetime.utcnow()
    cert = (x509.CertificateBuilder()
            .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "grace-" + service + " (rotated)")]))
            .issuer_name(ca_cert.subject)
            .public_key(key.public_key())
            .serial_number(x509.random_serial_number())
            .not_valid_before(now - datetime.timedelta(minutes=5))
            .not_valid_after(now + datetime.timedelta(days=2))
            .add_extension(x509.SubjectAlternativeName(
                [x509.DNSName(n) for n in sans.get_values_for_type(x509.DNSName)] +
                [x509.IPAddress(ipaddress.ip_address(a)) for a in sans.get_values_for_type(x509.IPAddress)]),
                critical=False)
            .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
                           critical=False)
            .sign(ca_key, hashes.SHA256()))
    # Replaced atomically (as a certificate manager does).
    with open(out_cert + ".tmp", "wb") as f:
        f.write(cert.public_bytes(serialization.Encoding.PEM))
    os.chmod(out_cert + ".tmp", 0o600)
    os.replace(out_cert + ".tmp", out_cert)
    return cert.public_bytes(serialization.Encoding.DER)


def served_certificate(port, certs):
    """The certificate a new TLS connection to 127.0.0.1:port is given (DER)."""
    context = ssl.create_default_context(cafile=os.path.join(certs, "ca.crt"))
    context.load_cert_chain(os.path.join(certs, "client.crt"), os.path.join(certs, "client.key"))
    context.set_alpn_protocols(["h2"])
    with socket.create_connection(("127.0.0.1", port), timeout=5) as raw:
        with context.wrap_socket(raw, server_hostname="localhost") as s:
            return s.getpeercert(binary_form=True)


def main():
    missing = [p for p in [GRACE] + [os.path.join(BUILD, "services", s, "grace-" + s)
                                     for s in ("gate", "llm", "autoencoder", "orchestrator")]
               if not os.path.exists(p)]
    if missing:
        print("SKIPPED: not built: " + ", ".join(missing))
        return 77
    shutil.rmtree(WORK, ignore_errors=True)
    os.makedirs(WORK)
    logs = os.path.join(WORK, "logs")
    os.makedirs(logs)
    stack_dir = os.path.join(WORK, "stack")
    certs = os.path.join(WORK, "certs")

    # Tiny artifacts (as tests/integration/test_support.cc trains them).
    twin = os.path.join(WORK, "twin")
    run(["data", "synth", "--seed", "7", "--scenes-per-robot", "60", "--out", twin], logs + "/synth.log")
    data = os.path.join(twin, "annotations.csv")
    run(["train", "gate", "--data", data, "--model", "lr", "--no-cv", "--candidates", "2", "--out",
         WORK + "/gate.model"], logs + "/train-gate.log")
    run(["train", "autoencoder", "--data", data, "--llm", "flan-t5-xxl", "--max-epochs", "3", "--out",
         WORK + "/autoencoder.model"], logs + "/train-ae.log")

    # Credentials: grace certs, plus a client that may assess but not explain.
    run(["certs", "--out", certs, "--tokens", "--days", "2"], logs + "/certs.log")
    assess_only = "assess-only-" + hashlib.sha256(os.urandom(16)).hexdigest()[:24]
    with open(os.path.join(certs, "tokens.txt"), "a") as f:
        f.write("robot-assess-only sha256:%s assess\n" % hashlib.sha256(assess_only.encode()).hexdigest())
    run(["certs", "--out", os.path.join(WORK, "foreign"), "--days", "2"], logs + "/certs-foreign.log")

    env = dict(os.environ, GRACE_TLS_REFRESH_S="1")
    run(["up", "--tls", "--detach", "--dir", stack_dir, "--certs-dir", certs, "--data", data,
         "--gate-model", WORK + "/gate.model", "--autoencoder-model", WORK + "/autoencoder.model",
         "--llm-backend", "sim", "--log-level", "info"], logs + "/up.log", env=env)
    try:
        return checks(stack_dir, certs, data, logs, assess_only, env)
    finally:
        run(["down", "--dir", stack_dir], logs + "/down.log", check_rc=False)


def checks(stack_dir, certs, data, logs, assess_only, env):
    state = json.load(open(os.path.join(stack_dir, "stack.json")))
    for key in ("tls_ca", "tls_client_cert", "tls_client_key", "token_file", "orchestrator"):
        check(key in state, "stack.json has " + key)
    with open(os.path.join(logs, "up.log")) as f:
        up_text = f.read()
    check("grpc.ssl_channel_credentials" in up_text and "--stack" in up_text, "grace up --tls prints how to call it")
    address = state["orchestrator"]
    ca, cert, key = state["tls_ca"], state["tls_client_cert"], state["tls_client_key"]
    client_token = read(state["token_file"]).decode().strip()
    admin_token = read(state["admin_token_file"]).decode().strip()
    scene = first_scene(data)
    assess_req = orchestrator_pb2.AssessRequest(scene=scene)
    svc = "/grace.v1.OrchestratorService/"

    def orchestrator(token=None, client_cert=cert, client_key=key, ca_file=ca):
        ch = tls_channel(address, ca_file, client_cert, client_key, token)
        return (method(ch, svc + "Assess", orchestrator_pb2.AssessRequest, orchestrator_pb2.AssessResponse),
                method(ch, svc + "Explain", orchestrator_pb2.ExplainScoresRequest,
                       orchestrator_pb2.ExplainScoresResponse),
                method(ch, svc + "GetModelInfo", types_pb2.GetModelInfoRequest, types_pb2.ModelInfo))

    assess, explain, info = orchestrator(client_token)
    answer = assess(assess_req, timeout=10)
    check(answer.scene_id == scene.scene_id and len(answer.final_scores) > 0, "a valid token gets its answer")
    # The person's scores: the answer's own actions, all "appropriate" (4).
    explain_req = orchestrator_pb2.ExplainScoresRequest(
        scene=scene, human_scores=[types_pb2.ActionScore(action=s.action, score=4.0) for s in answer.final_scores])
    check(call_code(explain, explain_req) == grpc.StatusCode.OK, "the client token may Explain")
    basic = info(types_pb2.GetModelInfoRequest(), timeout=10)
    check(basic.model_id != "" and len(basic.details) == 0, "GetModelInfo without admin: only the basics")
    _, _, admin_info = orchestrator(admin_token)
    full = admin_info(types_pb2.GetModelInfoRequest(), timeout=10)
    check(len(full.details) > 0, "GetModelInfo with admin: details")
    check(not any(v.startswith("/") for v in full.details.values()), "GetModelInfo details show no host paths")

    no_token, _, _ = orchestrator(None)
    check(call_code(no_token, assess_req) == grpc.StatusCode.UNAUTHENTICATED, "no token: UNAUTHENTICATED")
    wrong, _, _ = orchestrator("not-a-token-of-this-stack")
    check(call_code(wrong, assess_req) == grpc.StatusCode.UNAUTHENTICATED, "wrong token: UNAUTHENTICATED")
    limited_assess, limited_explain, _ = orchestrator(assess_only)
    check(call_code(limited_assess, assess_req) == grpc.StatusCode.OK, "assess-only token may Assess")
    check(call_code(limited_explain, explain_req) == grpc.StatusCode.PERMISSION_DENIED,
          "a token without explain calling Explain: PERMISSION_DENIED")

    plain = grpc.insecure_channel(address)
    plain_assess = method(plain, svc + "Assess", orchestrator_pb2.AssessRequest, orchestrator_pb2.AssessResponse)
    check(call_code(plain_assess, assess_req, metadata=[("authorization", "Bearer " + client_token)])
          != grpc.StatusCode.OK, "a plaintext channel fails")
    foreign = os.path.join(WORK, "foreign")
    stranger, _, _ = orchestrator(client_token, os.path.join(foreign, "client.crt"), os.path.join(foreign, "client.key"))
    check(call_code(stranger, assess_req) == grpc.StatusCode.UNAVAILABLE,
          "a client certificate from another CA is refused (handshake)")
    no_cert, _, _ = orchestrator(client_token, None, None)
    check(call_code(no_cert, assess_req) == grpc.StatusCode.UNAVAILABLE, "no client certificate: refused")

    # The backends serve the orchestrator's identity only.
    gate = next(s for s in state["services"] if s["name"] == "gate")
    gate_ch = tls_channel("127.0.0.1:%d" % gate["grpc"], ca, cert, key, client_token)
    classify = method(gate_ch, "/grace.v1.GateService/Classify", gate_pb2.ClassifyRequest, gate_pb2.ClassifyResponse)
    check(call_code(classify, gate_pb2.ClassifyRequest(scenes=[scene])) == grpc.StatusCode.PERMISSION_DENIED,
          "a backend called directly with a client token: PERMISSION_DENIED")
    gate_ch_no_token = tls_channel("127.0.0.1:%d" % gate["grpc"], ca, cert, key, None)
    classify2 = method(gate_ch_no_token, "/grace.v1.GateService/Classify", gate_pb2.ClassifyRequest,
                       gate_pb2.ClassifyResponse)
    check(call_code(classify2, gate_pb2.ClassifyRequest(scenes=[scene])) == grpc.StatusCode.UNAUTHENTICATED,
          "a backend called with a client certificate only: UNAUTHENTICATED")

    rotation(state, certs, data, logs, env)
    no_token_leaks(state, stack_dir, logs, [client_token, admin_token, assess_only])
    return 1 if FAILURES else 0


def rotation(state, certs, data, logs, env):
    port = int(state["orchestrator"].rsplit(":", 1)[1])
    before = served_certificate(port, certs)
    # Batches run back to back while the certificate changes; each is a new
    # process (a new connection), and none may fail a call.
    stop = threading.Event()
    results = []

    def batches():
        i = 0
        while not stop.is_set() or i < 2:
            out = os.path.join(WORK, "rotation-%d.jsonl" % i)
            summary = out + ".summary.json"
            rc = run(["batch", "--stack", os.path.join(WORK, "stack/stack.json"), "--in", data, "--out", out,
                      "--batch-size", "1", "--concurrency", "2", "--quiet", "--summary-json", summary],
                     os.path.join(logs, "batch-%d.log" % i), env=env, check_rc=False)
            failed = json.load(open(summary)).get("failed", -1) if os.path.exists(summary) else -1
            results.append((rc, failed))
            i += 1

    worker = threading.Thread(target=batches)
    worker.start()
    time.sleep(0.5)
    new_der = issue_server_cert(certs, "orchestrator", os.path.join(certs, "orchestrator.crt"),
                                os.path.join(certs, "orchestrator.key"))
    seen = False
    try:
        deadline = time.time() + 20
        while time.time() < deadline:
            if served_certificate(port, certs) == new_der:
                seen = True
                break
            time.sleep(0.2)
        time.sleep(1.5)  # the orchestrator's own client side (same file) reloads too
    finally:
        # A failed probe must end the test, not leave the batches running
        # until ctest's timeout.
        stop.set()
        worker.join()
    check(before != new_der and seen, "new connections see the replaced server certificate")
    check(len(results) >= 2 and all(rc == 0 and failed == 0 for rc, failed in results),
          "no failed call in %d batches during the rotation: %s" % (len(results), results))


def no_token_leaks(state, stack_dir, logs, tokens):
    texts = {}
    for d in (stack_dir, logs):
        for name in os.listdir(d):
            if name.endswith(".log"):
                with open(os.path.join(d, name), errors="replace") as f:
                    texts[name] = f.read()
    for s in state["services"]:
        with urllib.request.urlopen("http://127.0.0.1:%d/metrics" % s["metrics"], timeout=5) as r:
            texts[s["name"] + " /metrics"] = r.read().decode(errors="replace")
    check(any("UNAUTHENTICATED" in t for t in texts.values()), "refused calls are logged or counted")
    leaks = [(name, i) for name, t in texts.items() for i, tok in enumerate(tokens) if tok in t]
    check(not leaks, "no token in %d logs and /metrics pages (leaks: %s)" % (len(texts), leaks))


if __name__ == "__main__":
    sys.exit(main())
