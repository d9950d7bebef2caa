"""deploy/k8s/ as a cluster would take it, with no cluster here: every manifest validated by
kubeconform against the Kubernetes schemas (strict: no unknown field), the pieces checked to fit
each other, and the Deployment's arguments run by the real binary, answering the probes and
serving the metric the autoscaler scales on."""
import json
import re
import subprocess
import urllib.request

import pytest

from conftest import BUILD, ROOT
from nginx_proxy import DEPLOY

KUBECONFORM = ROOT / ".tools" / "bin" / "kubeconform"
SCHEMAS = ROOT / ".tools" / "k8s-schemas"
MANIFESTS = sorted((DEPLOY / "k8s").glob("*.yaml"))


def kubeconform(*paths):
    if not KUBECONFORM.exists() or not SCHEMAS.is_dir():
        pytest.fail("kubeconform or its schemas missing: run deploy/install-deps.sh")
    version = re.match(r"v(.*)-local-strict", next(SCHEMAS.iterdir()).name).group(1)
    location = f"{SCHEMAS}/{{{{ .NormalizedKubernetesVersion }}}}-local{{{{ .StrictSuffix }}}}/{{{{ .ResourceKind }}}}{{{{ .KindSuffix }}}}.json"
    return subprocess.run([str(KUBECONFORM), "-strict", "-summary", "-output", "json", "-kubernetes-version", version,
                           "-schema-location", location, *map(str, paths)], capture_output=True, text=True, timeout=120)


def documents():
    """Each manifest parsed into {kind: object} (one object of each kind)."""
    import yaml
    out = {}
    for path in MANIFESTS:
        for doc in yaml.safe_load_all(path.read_text()):
            assert doc["kind"] not in out, f"two {doc['kind']}s"
            out[doc["kind"]] = doc
    return out


def test_01_every_manifest_validates_against_the_kubernetes_schemas():
    r = kubeconform(*MANIFESTS)
    assert r.returncode == 0, r.stdout + r.stderr
    summary = json.loads(r.stdout)["summary"]
    assert summary["valid"] == 5 and summary["invalid"] == summary["errors"] == summary["skipped"] == 0, summary


def test_02_the_validator_refuses_a_wrong_type_and_an_unknown_field(tmp_path):
    text = (DEPLOY / "k8s" / "deployment.yaml").read_text()
    wrong_type = tmp_path / "wrong-type.yaml"
    wrong_type.write_text(text.replace("containerPort: 8080", 'containerPort: "8080"'))
    unknown = tmp_path / "unknown-field.yaml"
    unknown.write_text(text.replace("terminationGracePeriodSeconds: 15", "terminationGracePeriodSeconds: 15\n      gracePeriod: 15"))
    for path, problem in ((wrong_type, "containerPort"), (unknown, "gracePeriod")):
        r = kubeconform(path)
        assert r.returncode != 0 and problem in r.stdout, r.stdout


def test_03_the_pieces_fit_together():
    d = documents()
    assert set(d) == {"Deployment", "Service", "Ingress", "HorizontalPodAutoscaler", "PodDisruptionBudget"}, set(d)
    deployment, service, ingress, hpa = d["Deployment"], d["Service"], d["Ingress"], d["HorizontalPodAutoscaler"]
    labels = deployment["spec"]["template"]["metadata"]["labels"]
    assert deployment["spec"]["selector"]["matchLabels"].items() <= labels.items()
    assert service["spec"]["selector"].items() <= labels.items(), "the Service selects the pods"
    assert d["PodDisruptionBudget"]["spec"]["selector"]["matchLabels"].items() <= labels.items()
    container = deployment["spec"]["template"]["spec"]["containers"][0]
    port_names = {p["name"] for p in container["ports"]}
    assert {p["targetPort"] for p in service["spec"]["ports"]} <= port_names
    for probe in ("startupProbe", "readinessProbe", "livenessProbe"):
        assert container[probe]["httpGet"] == {"path": "/healthz", "port": "http"}, probe
    backend = ingress["spec"]["rules"][0]["http"]["paths"][0]["backend"]["service"]
    assert backend["name"] == service["metadata"]["name"]
    assert backend["port"]["name"] in {p["name"] for p in service["spec"]["ports"]}
    annotations = ingress["metadata"]["annotations"]
    assert annotations["nginx.ingress.kubernetes.io/upstream-hash-by"] == "$arg_session", "routing by session name"
    assert int(annotations["nginx.ingress.kubernetes.io/proxy-read-timeout"]) >= 3600
    assert hpa["spec"]["scaleTargetRef"] == {"apiVersion": "apps/v1", "kind": "Deployment",
                                             "name": deployment["metadata"]["name"]}
    # The pod's memory limit must hold what serve lets its sessions take, or the kernel kills the
    # pod before serve refuses a session.
    args = dict(a.removeprefix("--").split("=", 1) for a in container["args"])
    limit = container["resources"]["limits"]["memory"]
    assert limit.endswith("Gi") or limit.endswith("Mi"), limit
    limit_mib = float(limit[:-2]) * (1024 if limit.endswith("Gi") else 1)
    assert limit_mib > int(args["max-view-memory"]) + 512, (limit, args)
    assert int(args["max-sessions"]) > float(hpa["spec"]["metrics"][0]["pods"]["target"]["averageValue"])


def test_04_the_deployments_arguments_run_answer_the_probes_and_serve_the_scaled_metric():
    container = documents()["Deployment"]["spec"]["template"]["spec"]["containers"][0]
    metric = documents()["HorizontalPodAutoscaler"]["spec"]["metrics"][0]["pods"]["metric"]["name"]
    token = "k8s-test-token-0123456789"
    # The image's entrypoint with the manifest's arguments; loopback and a free port here.
    server = subprocess.Popen([str(BUILD / "bin" / "frameless"), "serve", "--bind", "127.0.0.1", "--port", "0",
                               *container["args"]], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env={"FRAMELESS_TOKEN": token})
    try:
        line = server.stdout.readline()
        match = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        assert match, (line, server.stderr.read() if server.poll() is not None else "")
        base = f"http://127.0.0.1:{match.group(1)}"
        with urllib.request.urlopen(base + "/healthz", timeout=30) as r:
            assert r.status == 200
        request = urllib.request.Request(base + "/metrics", headers={"Authorization": f"Bearer {token}"})
        with urllib.request.urlopen(request, timeout=30) as r:
            assert re.search(rf"^{metric} 0$", r.read().decode(), re.M), f"{metric} is served"
    finally:
        server.terminate()
        server.wait(timeout=30)
