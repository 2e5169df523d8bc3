#!/usr/bin/python3
"""Checks the Kubernetes manifests in deploy/k8s without a cluster.

    /usr/bin/python3 deploy/k8s/validate.py [--server build/release/server/motionprior-server]
    /usr/bin/python3 deploy/k8s/validate.py --self-test

Every manifest is parsed and checked against a schema of the Kubernetes API
fields these manifests may use (an unknown or misspelt field is an error, as
with kubectl's strict validation; no schema tool fits from Debian's packages:
bookworm's kubectl and python3-kubernetes predate gRPC probes and
autoscaling/v2). Then what the API server cannot see: names, labels and
selectors agree between the workloads, Services, HPA and PDB; probes and
Services reach the ports the container and the server's config open; the CPU
limit is the cores the worker and thread flags keep busy; the grace period
covers preStop and the server's drain; every file a flag names is in a mounted
ConfigMap or Secret key; the config has only keys server/server_config.cc
accepts; every flag is one `motionprior-server --help` lists (--server) or
server/main.cc declares, and every $(VAR) in the args an env var of the
container, a secretKeyRef to a key secrets.example.yaml has; a job store on
disk (SQLite) only in a one-replica StatefulSet, a PostgreSQL one (a URL, or
$(VAR) of an env var from a Secret whose example value is a URL) anywhere but
never with a password in the manifest; a PodDisruptionBudget for every
workload of several replicas. The components (tls/, shared-jobs/) are applied
as kustomize applies them (their resources added, JSON patches and
`$patch: delete` patches applied) alone and together, in the order the
kustomization must list them, and each result is checked the same way.

--self-test breaks copies of the manifests in known ways and fails unless the
checks catch each one. Needs python3-yaml (deploy/setup.sh).
"""
import argparse
import copy
import json
import pathlib
import re
import subprocess
import sys

import yaml

HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent.parent

# ---------------------------------------------------------------------------
# Schema: a field spec is a Python type (str, int, bool), a set of allowed
# strings, "quantity", "intstr", "strmap", a list [spec] or a dict of fields,
# where a leading "!" marks a required one.

META = {"!name": str, "namespace": str, "labels": "strmap", "annotations": "strmap"}
SELECTOR = {"!matchLabels": "strmap"}
EXEC = {"!command": [str]}
PROBE = {"grpc": {"!port": int, "service": str}, "exec": EXEC, "initialDelaySeconds": int, "periodSeconds": int,
         "timeoutSeconds": int, "failureThreshold": int, "successThreshold": int}
RESOURCE_LIST = {"cpu": "quantity", "memory": "quantity", "ephemeral-storage": "quantity"}
CONTAINER = {
    "!name": str, "!image": str, "imagePullPolicy": {"Always", "IfNotPresent", "Never"}, "command": [str],
    "args": [str],
    "env": [{"!name": str, "value": str,
             "valueFrom": {"secretKeyRef": {"!name": str, "!key": str, "optional": bool}}}],
    "ports": [{"name": str, "!containerPort": int, "protocol": {"TCP", "UDP", "SCTP"}}],
    "resources": {"requests": RESOURCE_LIST, "limits": RESOURCE_LIST},
    "startupProbe": PROBE, "readinessProbe": PROBE, "livenessProbe": PROBE,
    "lifecycle": {"preStop": {"exec": EXEC}},
    "securityContext": {"allowPrivilegeEscalation": bool, "readOnlyRootFilesystem": bool, "runAsNonRoot": bool,
                        "capabilities": {"drop": [str], "add": [str]}},
    "volumeMounts": [{"!name": str, "!mountPath": str, "readOnly": bool, "subPath": str}],
}
POD_SPEC = {
    "!containers": [CONTAINER], "terminationGracePeriodSeconds": int, "serviceAccountName": str,
    "securityContext": {"runAsNonRoot": bool, "runAsUser": int, "runAsGroup": int, "fsGroup": int,
                        "seccompProfile": {"!type": {"RuntimeDefault", "Localhost", "Unconfined"}}},
    "volumes": [{"!name": str, "configMap": {"!name": str, "defaultMode": int},
                 "secret": {"!secretName": str, "defaultMode": int},
                 "emptyDir": {"sizeLimit": "quantity", "medium": str},
                 "persistentVolumeClaim": {"!claimName": str}}],
}
TEMPLATE = {"!metadata": {"!labels": "strmap", "annotations": "strmap"}, "!spec": POD_SPEC}
SERVICE_PORT = {"name": str, "!port": int, "targetPort": "intstr", "protocol": {"TCP", "UDP", "SCTP"},
                "appProtocol": str}
SCHEMAS = {
    ("apps/v1", "Deployment"): {
        "replicas": int, "!selector": SELECTOR, "!template": TEMPLATE, "minReadySeconds": int,
        "strategy": {"type": {"RollingUpdate", "Recreate"},
                     "rollingUpdate": {"maxSurge": "intstr", "maxUnavailable": "intstr"}}},
    ("apps/v1", "StatefulSet"): {
        "!serviceName": str, "replicas": int, "!selector": SELECTOR, "!template": TEMPLATE,
        "podManagementPolicy": {"OrderedReady", "Parallel"},
        "volumeClaimTemplates": [{"!metadata": {"!name": str}, "!spec": {
            "!accessModes": [{"ReadWriteOnce", "ReadWriteOncePod", "ReadOnlyMany", "ReadWriteMany"}],
            "storageClassName": str, "!resources": {"!requests": {"!storage": "quantity"}}}}]},
    ("v1", "Service"): {
        "type": {"ClusterIP", "NodePort", "LoadBalancer"}, "clusterIP": str, "!selector": "strmap",
        "!ports": [SERVICE_PORT]},
    ("autoscaling/v2", "HorizontalPodAutoscaler"): {
        "!scaleTargetRef": {"!apiVersion": str, "!kind": str, "!name": str}, "minReplicas": int,
        "!maxReplicas": int,
        "metrics": [{"!type": {"Resource"}, "resource": {"!name": {"cpu", "memory"}, "!target": {
            "!type": {"Utilization", "AverageValue"}, "averageUtilization": int, "averageValue": "quantity"}}}],
        "behavior": {"scaleDown": {"stabilizationWindowSeconds": int}, "scaleUp": {"stabilizationWindowSeconds": int}}},
    ("policy/v1", "PodDisruptionBudget"): {"minAvailable": "intstr", "maxUnavailable": "intstr",
                                           "!selector": SELECTOR},
}
SECRET = {"!apiVersion": {"v1"}, "!kind": {"Secret"}, "!metadata": META,
          "type": {"Opaque", "kubernetes.io/tls"}, "stringData": "strmap", "data": "strmap"}
KUSTOMIZATION = {
    "!apiVersion": {"kustomize.config.k8s.io/v1beta1"}, "!kind": {"Kustomization"}, "resources": [str],
    "labels": [{"!pairs": "strmap", "includeSelectors": bool}], "components": [str], "namespace": str,
    "configMapGenerator": [{"!name": str, "files": [str]}], "images": [{"!name": str, "newName": str, "newTag": str}],
}
COMPONENT = {"!apiVersion": {"kustomize.config.k8s.io/v1alpha1"}, "!kind": {"Component"}, "resources": [str],
             "patches": [{"!path": str, "target": {"group": str, "version": str, "kind": str, "name": str}}]}
JSON_PATCH = [{"!op": {"add", "remove", "replace"}, "!path": str, "value": object}]
# A strategic merge patch that removes the resource it names.
DELETE_PATCH = {"!$patch": {"delete"}, "!apiVersion": str, "!kind": str, "!metadata": {"!name": str}}

# The components (subfolders), in the order a kustomization must list them:
# tls patches whichever workload is named motionprior-completion when it is
# applied, so shared-jobs' Deployment must exist by then.
COMPONENTS = ("shared-jobs", "tls")
# The combinations checked besides the plain manifests.
VARIANTS = (("tls",), ("shared-jobs",), ("shared-jobs", "tls"))

QUANTITY = re.compile(r"^[0-9]+(\.[0-9]+)?(m|k|M|G|T|Ki|Mi|Gi|Ti)?$")


def check_schema(value, spec, where, errors):
    if spec is object:
        return
    if isinstance(spec, dict):
        if not isinstance(value, dict):
            errors.append(f"{where}: expected an object")
            return
        fields = {k.lstrip("!"): s for k, s in spec.items()}
        for key in spec:
            if key.startswith("!") and key[1:] not in value:
                errors.append(f"{where}: required field {key[1:]!r} is missing")
        for key, item in value.items():
            if key not in fields:
                errors.append(f"{where}: unknown field {key!r}")
            else:
                check_schema(item, fields[key], f"{where}.{key}", errors)
    elif isinstance(spec, list):
        if not isinstance(value, list):
            errors.append(f"{where}: expected a list")
            return
        for i, item in enumerate(value):
            check_schema(item, spec[0], f"{where}[{i}]", errors)
    elif isinstance(spec, set):
        if value not in spec:
            errors.append(f"{where}: {value!r} is not one of {sorted(spec)}")
    elif spec == "strmap":
        if not isinstance(value, dict) or not all(isinstance(v, str) for v in value.values()):
            errors.append(f"{where}: expected a map of strings (quote numbers and booleans)")
    elif spec == "quantity":
        if isinstance(value, bool) or not QUANTITY.match(str(value)):
            errors.append(f"{where}: {value!r} is not a resource quantity")
    elif spec == "intstr":
        if isinstance(value, bool) or not isinstance(value, (int, str)):
            errors.append(f"{where}: expected a number or a name")
    elif spec is int:
        if isinstance(value, bool) or not isinstance(value, int):
            errors.append(f"{where}: expected a whole number")
    elif not isinstance(value, spec):
        errors.append(f"{where}: expected {spec.__name__}")


def cores(quantity):
    text = str(quantity)
    return float(text[:-1]) / 1000 if text.endswith("m") else float(text)


def mebibytes(quantity):
    units = {"Ki": 2**-10, "Mi": 1, "Gi": 2**10, "Ti": 2**20, "k": 1e3 / 2**20, "M": 1e6 / 2**20, "G": 1e9 / 2**20}
    match = re.match(r"^([0-9.]+)([A-Za-z]*)$", str(quantity))
    return float(match.group(1)) * units.get(match.group(2), 2**-20)


# ---------------------------------------------------------------------------
# What the server accepts.

def accepted_config_keys():
    """The JSON keys server_config.cc accepts: {"": top-level, "tls": ..., ...}."""
    source = (REPO / "server" / "server_config.cc").read_text()
    lists = {}
    top = re.search(r"RejectUnknown\(root,\s*\{(.*?)\}", source, re.S)
    if top:
        lists[""] = set(re.findall(r'"(\w+)"', top.group(1)))
    for section, keys in re.findall(r'root\.find\("(\w+)"\).*?RejectUnknown\(\*it,\s*\{(.*?)\}', source, re.S):
        lists[section] = set(re.findall(r'"(\w+)"', keys))
    if not lists.get("") or "completion" not in lists:
        sys.exit("validate.py: could not read the accepted config keys from server/server_config.cc")
    return lists


def server_flags(binary):
    help_text = subprocess.run([binary, "--help"], capture_output=True, text=True, check=True).stdout
    return set(re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", help_text))


def parse_args(args):
    """["--a=1", "--b"] -> {"--a": "1", "--b": None}, with duplicates reported."""
    flags, duplicates = {}, []
    for arg in args:
        name, _, value = arg.partition("=")
        if name in flags:
            duplicates.append(name)
        flags[name] = value if "=" in arg else None
    return flags, duplicates


# ---------------------------------------------------------------------------
# Loading.

def load_yaml_documents(path):
    return [doc for doc in yaml.safe_load_all(path.read_text()) if doc is not None]


def load_component(name):
    folder = HERE / name
    component = {"kustomization": yaml.safe_load((folder / "kustomization.yaml").read_text()), "resources": [],
                 "patches": {}, "yaml_files": sorted(p.name for p in folder.glob("*.yaml"))}
    for path in component["kustomization"].get("resources", []):
        for doc in load_yaml_documents(folder / path):
            component["resources"].append((f"{name}/{path}", doc))
    for patch in component["kustomization"].get("patches", []):
        component["patches"][patch["path"]] = yaml.safe_load((folder / patch["path"]).read_text())
    return component


def load_bundle():
    """Everything the checks read, as plain data (so the self-test can break copies)."""
    kustomization = yaml.safe_load((HERE / "kustomization.yaml").read_text())
    bundle = {"kustomization": kustomization, "resources": [], "files": {}, "secrets": [],
              "components": {name: load_component(name) for name in COMPONENTS},
              "component_dirs": sorted(p.parent.name for p in HERE.glob("*/kustomization.yaml")),
              "image_config": json.loads((REPO / "docker" / "server.json").read_text())}
    for name in kustomization.get("resources", []):
        for doc in load_yaml_documents(HERE / name):
            bundle["resources"].append((name, doc))
    for generator in kustomization.get("configMapGenerator", []):
        for entry in generator.get("files", []):
            key, _, path = entry.rpartition("=")
            bundle["files"][(generator["name"], key or path)] = (HERE / path).read_text()
    bundle["secrets"] = load_yaml_documents(HERE / "secrets.example.yaml")
    bundle["yaml_files"] = sorted(p.name for p in HERE.glob("*.yaml"))
    return bundle


# ---------------------------------------------------------------------------
# Checks.

def matches(selector, labels):
    return bool(selector) and all(labels.get(k) == v for k, v in selector.items())


def check_config(config, where, keys, errors):
    for key, value in config.items():
        if key not in keys[""]:
            errors.append(f"{where}: key {key!r} is not one server/server_config.cc accepts")
        elif isinstance(value, dict) and key in keys:
            for inner in value:
                if inner not in keys[key]:
                    errors.append(f"{where}: key {key}.{inner!r} is not one server/server_config.cc accepts")
    for key in ("checkpoint", "body_model", "sequence_prior"):
        check_model_path(config.get(key), f"{where}: {key}", errors)
    check_model_path(config.get("completion", {}).get("init_encoder"), f"{where}: completion.init_encoder", errors)


def check_model_path(path, where, errors):
    # The image has models/ at /opt/motionprior/models (docker/Dockerfile).
    if path is None:
        return
    if not path.startswith("/opt/motionprior/models/"):
        errors.append(f"{where}: {path} is not in the image's /opt/motionprior/models/")
    elif not (REPO / "models" / path.removeprefix("/opt/motionprior/models/")).is_file():
        errors.append(f"{where}: {path} is not a file of models/")


def mounted_key(path, container, volumes, sources):
    """The (kind, name, key) a file path reads, or None when no mount holds it."""
    for mount in container.get("volumeMounts", []):
        prefix = mount["mountPath"].rstrip("/") + "/"
        if path.startswith(prefix):
            volume = volumes.get(mount["name"], {})
            key = path[len(prefix):]
            if "configMap" in volume:
                source = ("ConfigMap", volume["configMap"]["name"], key)
            elif "secret" in volume:
                source = ("Secret", volume["secret"]["secretName"], key)
            else:
                return None
            return source if source in sources else None
    return None


def check_workload(doc, where, ctx, errors):
    kind, spec = doc["kind"], doc["spec"]
    pod = spec["template"]["spec"]
    labels = spec["template"]["metadata"].get("labels", {})
    if not matches(spec["selector"]["matchLabels"], labels):
        errors.append(f"{where}: selector.matchLabels does not match the pod template's labels")
    for key in ("app.kubernetes.io/name", "app.kubernetes.io/component"):
        if key not in labels:
            errors.append(f"{where}: the pod template has no {key} label")
    if len(pod["containers"]) != 1:
        errors.append(f"{where}: expected the server as the only container")
        return
    container = pod["containers"][0]
    volumes = {v["name"]: v for v in pod.get("volumes", [])}
    claims = {c["metadata"]["name"] for c in spec.get("volumeClaimTemplates", [])}
    for mount in container.get("volumeMounts", []):
        if mount["name"] not in volumes and mount["name"] not in claims:
            errors.append(f"{where}: volumeMount {mount['name']!r} has no volume")
    ports = {p["containerPort"]: p.get("name") for p in container.get("ports", [])}

    if container.get("command") != ["motionprior-server"]:
        errors.append(f"{where}: command must be [motionprior-server] (explicit flags, not the image's env entrypoint)")
    flags, duplicates = parse_args(container.get("args", []))
    for name in duplicates:
        errors.append(f"{where}: flag {name} given twice")
    for name in flags:
        if not name.startswith("--"):
            errors.append(f"{where}: argument {name!r} is not a --flag")
        elif name not in ctx["server_flags"]:
            errors.append(f"{where}: {name} is not a flag of motionprior-server")

    # Env vars: Secret keys that exist; $(VAR) in args only of defined vars
    # (Kubernetes passes an undefined reference on literally).
    env = {}
    for var in container.get("env", []):
        env[var["name"]] = var
        ref = var.get("valueFrom", {}).get("secretKeyRef")
        if ref and ("Secret", ref["name"], ref["key"]) not in ctx["sources"]:
            errors.append(f"{where}: env {var['name']} takes key {ref['key']!r} of Secret {ref['name']}, "
                          f"which secrets.example.yaml does not have")
        elif ("value" in var) == ("valueFrom" in var):
            errors.append(f"{where}: env {var['name']} needs exactly one of value, valueFrom")
    for arg in container.get("args", []):
        for name in re.findall(r"(?<!\$)\$\(([A-Za-z_][A-Za-z0-9_]*)\)", arg):
            if name not in env:
                errors.append(f"{where}: {arg}: $({name}) is no env var of the container (it would stay literal)")

    # Files the flags name must come from a mounted ConfigMap or Secret key.
    config = {}
    for name in ("--config", "--token-file", "--tls-cert", "--tls-key", "--tls-client-ca"):
        if flags.get(name):
            source = mounted_key(flags[name], container, volumes, ctx["sources"])
            if not source:
                errors.append(f"{where}: {name}={flags[name]} is not a key of a mounted ConfigMap or Secret")
            elif name == "--config":
                config = ctx["configs"][source[1:]]
    if not flags.get("--config"):
        errors.append(f"{where}: no --config")
    completion = config.get("completion", {})

    def setting(flag, value, default):
        return int(flags[flag]) if flags.get(flag) else value if value is not None else default

    workers = setting("--workers", config.get("workers"), 0)
    threads = setting("--torch-threads", config.get("torch_threads"), 0)
    job_workers = setting("--completion-workers", completion.get("workers"), 1)
    job_threads = setting("--completion-torch-threads", completion.get("torch_threads"), 1)
    if workers <= 0 or threads <= 0:
        errors.append(f"{where}: workers and torch threads must be explicit (by default the server sizes itself by "
                      f"the node's cores, not the CPU limit)")
    resources = container.get("resources", {})
    requests, limits = resources.get("requests", {}), resources.get("limits", {})
    for resource in ("cpu", "memory"):
        if resource not in requests or resource not in limits:
            errors.append(f"{where}: resources need requests and limits of {resource}")
    if "cpu" in requests and "cpu" in limits:
        busy = workers * threads + job_workers * job_threads
        if cores(requests["cpu"]) > cores(limits["cpu"]):
            errors.append(f"{where}: cpu request {requests['cpu']} exceeds the limit {limits['cpu']}")
        if cores(limits["cpu"]) != busy:
            errors.append(f"{where}: cpu limit {limits['cpu']} is not the {busy} cores the flags keep busy "
                          f"({workers} x {threads} request threads + {job_workers} x {job_threads} job threads)")
        if cores(requests["cpu"]) < workers * threads:
            errors.append(f"{where}: cpu request {requests['cpu']} is below the request workers' "
                          f"{workers * threads} threads")
    if "memory" in requests and "memory" in limits and mebibytes(requests["memory"]) > mebibytes(limits["memory"]):
        errors.append(f"{where}: memory request {requests['memory']} exceeds the limit {limits['memory']}")

    # Ports: the server's address, the probes, the metrics and their annotation.
    address = config.get("address", "")
    if flags.get("--address"):
        address = flags["--address"]
    grpc_port = int(address.rpartition(":")[2]) if address.rpartition(":")[2].isdigit() else None
    if grpc_port not in ports:
        errors.append(f"{where}: the server's address {address!r} is not on a containerPort ({sorted(ports)})")
    if not flags.get("--tls-cert") and "--allow-insecure" not in flags and not config.get("allow_insecure"):
        errors.append(f"{where}: plaintext on {address} needs --allow-insecure (the server refuses it otherwise)")
    for probe_name in ("startupProbe", "readinessProbe", "livenessProbe"):
        probe = container.get(probe_name)
        if probe is None:
            errors.append(f"{where}: no {probe_name}")
            continue
        handlers = [h for h in ("grpc", "exec") if h in probe]
        if len(handlers) != 1:
            errors.append(f"{where}: {probe_name} needs exactly one of grpc, exec")
        elif "grpc" in probe:
            if probe["grpc"]["port"] != grpc_port:
                errors.append(f"{where}: {probe_name} asks port {probe['grpc']['port']}, the server is on {grpc_port}")
            if flags.get("--tls-cert"):
                errors.append(f"{where}: {probe_name} is a gRPC probe of a TLS server (the kubelet's speaks plaintext)")
        else:
            command = probe["exec"]["command"]
            target = next((a.partition("=")[2] for a in command if a.startswith("--target=")), "")
            if command[:1] != ["motionprior"] or command[-1:] != ["health"] or not target.endswith(f":{grpc_port}"):
                errors.append(f"{where}: {probe_name} must run `motionprior --target=127.0.0.1:{grpc_port} ... health`")
            for arg in command:
                if arg.startswith("--ca=") and not mounted_key(arg[5:], container, volumes, ctx["sources"]):
                    errors.append(f"{where}: {probe_name}'s {arg} is not a key of a mounted Secret")
    startup = container.get("startupProbe", {})
    if startup.get("periodSeconds", 10) * startup.get("failureThreshold", 3) < 60:
        errors.append(f"{where}: the startupProbe allows under 60 s for the model to load")
    metrics = flags.get("--metrics-address")
    annotations = spec["template"]["metadata"].get("annotations", {})
    if metrics:
        metrics_port = int(metrics.rpartition(":")[2])
        if not metrics.startswith("127.") and "--allow-insecure" not in flags and not config.get("allow_insecure"):
            errors.append(f"{where}: --metrics-address {metrics} off loopback needs --allow-insecure (plain HTTP)")
        if metrics_port not in ports:
            errors.append(f"{where}: --metrics-address port {metrics_port} is not a containerPort")
        if annotations.get("prometheus.io/scrape") != "true" or annotations.get("prometheus.io/port") != str(metrics_port):
            errors.append(f"{where}: prometheus.io/scrape and prometheus.io/port do not announce port {metrics_port}")

    # Termination: the preStop pause and the server's drain fit the grace period.
    pre_stop = container.get("lifecycle", {}).get("preStop", {}).get("exec", {}).get("command", [])
    pause = float(pre_stop[1]) if pre_stop[:1] == ["sleep"] and len(pre_stop) == 2 else 0.0
    drain = float(flags["--shutdown-grace-s"]) if flags.get("--shutdown-grace-s") else config.get("shutdown_grace_s", 5)
    grace = pod.get("terminationGracePeriodSeconds", 30)
    if grace <= pause + drain:
        errors.append(f"{where}: terminationGracePeriodSeconds {grace} leaves no time after preStop ({pause:g} s) "
                      f"and the drain (shutdown_grace_s {drain:g})")

    security = pod.get("securityContext", {})
    if not security.get("runAsNonRoot") or security.get("runAsUser") != 10001:
        errors.append(f"{where}: must run as the image's non-root user 10001 (runAsNonRoot, runAsUser)")

    # Completion jobs: an SQLite file has one home, a one-replica StatefulSet;
    # a PostgreSQL database is shared by any number of replicas.
    store = flags["--job-store"] if flags.get("--job-store") else completion.get("store", "out/jobs.sqlite")
    shown, origin = store, None
    reference = re.fullmatch(r"\$\(([A-Za-z_][A-Za-z0-9_]*)\)", store or "")
    if reference and reference.group(1) in env:
        var = env[reference.group(1)]
        ref = var.get("valueFrom", {}).get("secretKeyRef")
        if ref:
            origin = f"Secret {ref['name']} key {ref['key']}"
            store = ctx["secret_values"].get((ref["name"], ref["key"]))  # None: reported above
        else:
            store = var.get("value", store)
        shown = f"{shown} ({origin or 'env ' + reference.group(1)}: {store})"
    shared = bool(store) and store.startswith(("postgresql://", "postgres://"))
    if shared:
        literal = re.sub(r"\$\([A-Za-z_][A-Za-z0-9_]*\)", "", store)
        if origin is None and (re.match(r"^postgres(ql)?://[^/@]*:[^/@]+@", literal)
                               or re.search(r"[?&]password=[^&]", literal)):
            errors.append(f"{where}: job store {store} has a password in the manifest; take the URL from a "
                          f"Secret (env valueFrom.secretKeyRef and --job-store=$(VAR))")
    elif store:
        claim_mounts = [m["mountPath"].rstrip("/") + "/" for m in container.get("volumeMounts", [])
                        if m["name"] in claims]
        path = store.removeprefix("sqlite:")
        if kind != "StatefulSet" or spec.get("replicas", 1) != 1:
            errors.append(f"{where}: job store {shown} on disk needs a StatefulSet of 1 replica (one server per "
                          f"file; several replicas need a postgresql:// store)")
        elif not any(path.startswith(prefix) for prefix in claim_mounts):
            errors.append(f"{where}: job store {shown} is not on a volumeClaimTemplate (jobs would not survive)")
    return labels, set(ports.values()) | set(ports), shared


def check_set(resources, ctx, errors):
    """Cross-checks one set of resources (the plain one or a variant); returns
    its workloads: (kind, name) -> (doc, pod labels, container ports, shared store)."""
    workloads, wheres = {}, {}
    for where, doc in resources:
        if doc["kind"] in ("Deployment", "StatefulSet"):
            result = check_workload(doc, where, ctx, errors)
            if result:
                workloads[(doc["kind"], doc["metadata"]["name"])] = (doc, *result)
                wheres[(doc["kind"], doc["metadata"]["name"])] = where
    by_kind = {}
    for where, doc in resources:
        by_kind.setdefault(doc["kind"], []).append((where, doc))

    def selected(selector, where, what):
        hits = [key for key, (_, labels, _, _) in workloads.items() if matches(selector, labels)]
        if len(hits) != 1:
            errors.append(f"{where}: {what} selects {len(hits)} workloads ({hits}); it must select exactly one")
            return None
        return hits[0]

    services = {}
    for where, doc in by_kind.get("Service", []):
        services[doc["metadata"]["name"]] = doc
        hit = selected(doc["spec"]["selector"], where, "the selector")
        if hit:
            for port in doc["spec"]["ports"]:
                target = port.get("targetPort", port["port"])
                if target not in workloads[hit][2]:
                    errors.append(f"{where}: targetPort {target!r} is no port of {hit[1]}'s container")
    for (kind, name), (doc, labels, _, _) in workloads.items():
        if kind == "StatefulSet":
            governing = services.get(doc["spec"]["serviceName"])
            if not governing or governing["spec"].get("clusterIP") != "None" or not matches(
                    governing["spec"]["selector"], labels):
                errors.append(f"{name}: serviceName must be a headless Service selecting its pods")
    min_replicas = {}
    for where, doc in by_kind.get("HorizontalPodAutoscaler", []):
        ref = doc["spec"]["scaleTargetRef"]
        target = workloads.get((ref["kind"], ref["name"]))
        if not target or ref["apiVersion"] != "apps/v1":
            errors.append(f"{where}: scaleTargetRef {ref} is none of the workloads")
            continue
        if "replicas" in target[0]["spec"]:
            errors.append(f"{where}: {ref['name']} sets replicas, which every kubectl apply would reset under the HPA")
        low, high = doc["spec"].get("minReplicas", 1), doc["spec"]["maxReplicas"]
        if not 1 <= low <= high:
            errors.append(f"{where}: minReplicas {low} and maxReplicas {high} are not 1 <= min <= max")
        min_replicas[(ref["kind"], ref["name"])] = low
    budgeted = set()
    for where, doc in by_kind.get("PodDisruptionBudget", []):
        hit = selected(doc["spec"]["selector"]["matchLabels"], where, "the selector")
        if hit is None:
            continue
        budgeted.add(hit)
        replicas = min_replicas.get(hit, workloads[hit][0]["spec"].get("replicas", 1))
        available, unavailable = doc["spec"].get("minAvailable"), doc["spec"].get("maxUnavailable")
        if (available is None) == (unavailable is None):
            errors.append(f"{where}: needs exactly one of minAvailable, maxUnavailable")
        if isinstance(available, int) and available >= replicas:
            errors.append(f"{where}: minAvailable {available} with {replicas} replicas blocks every node drain")
        if unavailable in (0, "0%"):
            errors.append(f"{where}: maxUnavailable {unavailable} blocks every node drain")
    for key, (doc, _, _, _) in workloads.items():
        replicas = min_replicas.get(key, doc["spec"].get("replicas", 1))
        if replicas > 1 and key not in budgeted:
            errors.append(f"{wheres[key]}: {key[0]} {key[1]} has {replicas} replicas and no PodDisruptionBudget "
                          f"(a drain may take them all at once)")
    return workloads


def apply_json_patch(doc, operations, where):
    """RFC 6902 add / remove / replace, as kustomize applies a JSON patch."""
    doc = copy.deepcopy(doc)
    for op in operations:
        *parents, last = [p.replace("~1", "/").replace("~0", "~") for p in op["path"].split("/")[1:]]
        node = doc
        for part in parents:
            node = node[int(part)] if isinstance(node, list) else node[part]
        if isinstance(node, list):
            index = len(node) if last == "-" else int(last)
            if op["op"] == "add":
                node.insert(index, op["value"])
            elif op["op"] == "replace":
                node[index] = op["value"]
            elif op["op"] == "remove":
                del node[index]
        else:
            if op["op"] in ("add", "replace"):
                if op["op"] == "replace" and last not in node:
                    raise ValueError(f"{where}: replace of {op['path']}: no such field")
                node[last] = op["value"]
            elif op["op"] == "remove":
                del node[last]
    return doc


def target_matches(target, doc):
    """A kustomize patch target (group, version, kind, name; exact values) against a resource."""
    group, _, version = doc["apiVersion"].rpartition("/")
    actual = {"group": group, "version": version, "kind": doc["kind"], "name": doc["metadata"]["name"]}
    return bool(target) and all(actual[k] == v for k, v in target.items())


def apply_component(resources, name, component, errors):
    """The resources after kustomize applied the component: its resources added,
    then each patch: a JSON patch on every resource its target selects, or a
    strategic merge `$patch: delete` removing the resource it names."""
    resources = list(resources) + list(component["resources"])
    for entry in component["kustomization"].get("patches", []):
        path, target = entry["path"], entry.get("target")
        patch = component["patches"][path]
        if isinstance(patch, list):
            if not target:
                errors.append(f"{name}/kustomization.yaml: the JSON patch {path} needs a target")
                continue
            hits = [i for i, (_, doc) in enumerate(resources) if target_matches(target, doc)]
            if not hits:
                errors.append(f"{name}/kustomization.yaml: patch target {target} is none of the resources")
            for i in hits:
                where, doc = resources[i]
                try:
                    resources[i] = (where, apply_json_patch(doc, patch, f"{name}/{path} on {doc['metadata']['name']}"))
                except (ValueError, KeyError, IndexError) as e:
                    errors.append(f"{name}/{path}: cannot be applied to {doc['metadata']['name']}: {e}")
        elif isinstance(patch, dict) and patch.get("$patch") == "delete":
            named = (patch["apiVersion"], patch["kind"], patch["metadata"]["name"])
            hits = [i for i, (_, doc) in enumerate(resources)
                    if (doc["apiVersion"], doc["kind"], doc["metadata"]["name"]) == named]
            if target or len(hits) != 1:
                errors.append(f"{name}/{path}: deletes {named[1]} {named[2]}, none of the resources"
                              + (" (a delete patch names its resource itself, no target)" if target else ""))
            for i in reversed(hits):
                del resources[i]
        else:
            errors.append(f"{name}/{path}: validate.py applies JSON patches and $patch: delete patches only")
    return resources


def check_resource_schema(where, doc, errors):
    schema = SCHEMAS.get((doc.get("apiVersion"), doc.get("kind")))
    if schema is None:
        errors.append(f"{where}: unknown apiVersion/kind {doc.get('apiVersion')}/{doc.get('kind')}")
        return
    check_schema(doc, {"!apiVersion": str, "!kind": str, "!metadata": META, "!spec": schema},
                 f"{where}: {doc['kind']} {doc.get('metadata', {}).get('name')}", errors)


def check_bundle(bundle, server_flag_set):
    errors = []
    keys = accepted_config_keys()
    kustomization = bundle["kustomization"]
    check_schema(kustomization, KUSTOMIZATION, "kustomization.yaml", errors)
    enabled = kustomization.get("components", [])
    for name in enabled:
        if name not in COMPONENTS:
            errors.append(f"kustomization.yaml: component {name!r} is none of {list(COMPONENTS)}")
    known = [name for name in enabled if name in COMPONENTS]
    if known != sorted(known, key=COMPONENTS.index):
        errors.append(f"kustomization.yaml: components {enabled}: shared-jobs must come before tls "
                      f"(tls patches the completion workload that exists when it is applied)")
    for name in bundle["component_dirs"]:
        if name not in COMPONENTS:
            errors.append(f"{name}/: a component validate.py does not check (add it to COMPONENTS)")
    for name, component in bundle["components"].items():
        check_schema(component["kustomization"], COMPONENT, f"{name}/kustomization.yaml", errors)
        used = {p["path"] for p in component["kustomization"].get("patches", [])}
        used |= set(component["kustomization"].get("resources", []))
        for file in component["yaml_files"]:
            if file not in used | {"kustomization.yaml"}:
                errors.append(f"{name}/{file}: not listed in {name}/kustomization.yaml")
        for path, patch in component["patches"].items():
            check_schema(patch, DELETE_PATCH if isinstance(patch, dict) else JSON_PATCH, f"{name}/{path}", errors)
        for where, doc in component["resources"]:
            check_resource_schema(where, doc, errors)
    listed = set(kustomization.get("resources", []))
    for name in bundle["yaml_files"]:
        if name not in listed | {"kustomization.yaml", "secrets.example.yaml"}:
            errors.append(f"{name}: not listed in kustomization.yaml's resources")
    for where, doc in bundle["resources"]:
        check_resource_schema(where, doc, errors)
    for doc in bundle["secrets"]:
        check_schema(doc, SECRET, f"secrets.example.yaml: {doc.get('metadata', {}).get('name')}", errors)
    if errors:
        return errors  # the cross-checks below assume well-formed documents

    sources, configs = set(), {}
    for (name, key), text in bundle["files"].items():
        sources.add(("ConfigMap", name, key))
        try:
            configs[(name, key)] = json.loads(text)
        except json.JSONDecodeError as e:
            errors.append(f"ConfigMap {name} key {key}: not JSON: {e}")
            continue
        check_config(configs[(name, key)], f"ConfigMap {name} key {key}", keys, errors)
    check_config(bundle["image_config"], "docker/server.json", keys, errors)
    secret_values = {}
    for doc in bundle["secrets"]:
        for key, value in {**doc.get("data", {}), **doc.get("stringData", {})}.items():
            secret_values[(doc["metadata"]["name"], key)] = value
    if errors:
        return errors
    # The plain manifests read only the tokens Secret; a component may read the others.
    base_sources = sources | {("Secret", s, k) for s, k in secret_values if s == "motionprior-tokens"}
    ctx = {"server_flags": server_flag_set, "configs": configs, "sources": base_sources,
           "secret_values": secret_values}
    check_set(bundle["resources"], ctx, errors)

    variant_ctx = dict(ctx, sources=sources | {("Secret", s, k) for s, k in secret_values})
    for variant in VARIANTS:
        label = "+".join(variant)
        resources = bundle["resources"]
        for name in variant:
            resources = apply_component(resources, name, bundle["components"][name], errors)
        resources = [(f"{label} {where}", doc) for where, doc in resources]
        workloads = check_set(resources, variant_ctx, errors)
        if "tls" in variant:
            for (kind, name), (doc, _, _, _) in workloads.items():
                if not any(a.startswith("--tls-cert=") for a in doc["spec"]["template"]["spec"]["containers"][0].get(
                        "args", [])):
                    errors.append(f"{label}: {kind} {name} has no --tls-cert")
        if "shared-jobs" in variant:
            completion = [(key, w) for key, w in workloads.items()
                          if w[1].get("app.kubernetes.io/component") == "completion"]
            if len(completion) != 1 or completion[0][0][0] != "Deployment" or not completion[0][1][3]:
                errors.append(f"{label}: the completion workloads are {[key for key, _ in completion]}; expected "
                              f"one Deployment on a PostgreSQL job store (the StatefulSet deleted)")
    return list(dict.fromkeys(errors))  # a component's own faults show once, not per variant


# ---------------------------------------------------------------------------
# Self-test: each case breaks a copy and names what the checks must say.

def resource(bundle, kind, name=None):
    return next(doc for _, doc in bundle["resources"]
                if doc["kind"] == kind and (name is None or doc["metadata"]["name"] == name))


def container(bundle, kind="Deployment"):
    return resource(bundle, kind)["spec"]["template"]["spec"]["containers"][0]


def shared(bundle, kind="Deployment"):
    """A resource of the shared-jobs component."""
    return next(doc for _, doc in bundle["components"]["shared-jobs"]["resources"] if doc["kind"] == kind)


def shared_container(bundle):
    return shared(bundle)["spec"]["template"]["spec"]["containers"][0]


def replace_arg(args, prefix, new):
    args[next(i for i, a in enumerate(args) if a.startswith(prefix))] = new


def set_config(bundle, key, value):
    config = json.loads(bundle["files"][("motionprior-config", "server.json")])
    config[key] = value
    bundle["files"][("motionprior-config", "server.json")] = json.dumps(config)


SELF_TESTS = [
    ("unknown apiVersion", "unknown apiVersion/kind",
     lambda b: resource(b, "HorizontalPodAutoscaler").update(apiVersion="autoscaling/v9")),
    ("misspelt field", "unknown field 'readinesProbe'",
     lambda b: container(b).update(readinesProbe=container(b).pop("readinessProbe"))),
    ("missing required field", "required field 'containerPort'",
     lambda b: container(b)["ports"][0].pop("containerPort")),
    ("bad quantity", "is not a resource quantity",
     lambda b: container(b)["resources"]["limits"].update(memory="lots")),
    ("selector off the template", "selector.matchLabels does not match",
     lambda b: resource(b, "Deployment")["spec"]["selector"]["matchLabels"].update(
         {"app.kubernetes.io/component": "other"})),
    ("Service selecting nothing", "selects 0 workloads",
     lambda b: resource(b, "Service", "motionprior")["spec"]["selector"].update({"app.kubernetes.io/name": "x"})),
    ("Service port name", "targetPort 'grcp'",
     lambda b: resource(b, "Service", "motionprior")["spec"]["ports"][0].update(targetPort="grcp")),
    ("PDB selecting both workloads", "selects 2 workloads",
     lambda b: resource(b, "PodDisruptionBudget")["spec"]["selector"]["matchLabels"].pop(
         "app.kubernetes.io/component")),
    ("PDB blocking drains", "blocks every node drain",
     lambda b: resource(b, "PodDisruptionBudget")["spec"].update(minAvailable=2)),
    ("HPA target", "is none of the workloads",
     lambda b: resource(b, "HorizontalPodAutoscaler")["spec"]["scaleTargetRef"].update(name="motionprior-x")),
    ("replicas under an HPA", "sets replicas",
     lambda b: resource(b, "Deployment")["spec"].update(replicas=3)),
    ("probe port", "readinessProbe asks port 50052",
     lambda b: container(b)["readinessProbe"]["grpc"].update(port=50052)),
    ("requests over limits", "memory request 4Gi exceeds",
     lambda b: container(b)["resources"]["requests"].update(memory="4Gi")),
    ("CPU limit off the flags", "is not the 4 cores the flags keep busy",
     lambda b: container(b)["args"].__setitem__(container(b)["args"].index("--workers=2"), "--workers=3")),
    ("workers left to the node", "must be explicit",
     lambda b: container(b)["args"].remove("--torch-threads=1")),
    ("unknown server flag", "--wokers is not a flag",
     lambda b: container(b)["args"].append("--wokers=2")),
    ("unknown config key", "'shutdown_grace' is not one",
     lambda b: set_config(b, "shutdown_grace", 20)),
    ("config not JSON", "not JSON",
     lambda b: b["files"].update({("motionprior-config", "server.json"): "{\"address\": "})),
    ("missing model file", "is not a file of models/",
     lambda b: set_config(b, "checkpoint", "/opt/motionprior/models/prior_v99.ckpt")),
    ("grace period under the drain", "leaves no time",
     lambda b: resource(b, "Deployment")["spec"]["template"]["spec"].update(terminationGracePeriodSeconds=20)),
    ("token file not mounted", "--token-file=/etc/motionprior/secret/tokens is not a key",
     lambda b: container(b)["args"].__setitem__(2, "--token-file=/etc/motionprior/secret/tokens")),
    ("job store on disk in the Deployment", "needs a StatefulSet of 1 replica",
     lambda b: container(b)["args"].append("--job-store=/var/lib/motionprior/jobs.sqlite")),
    ("completion scaled out", "needs a StatefulSet of 1 replica",
     lambda b: resource(b, "StatefulSet")["spec"].update(replicas=2)),
    ("plaintext without --allow-insecure", "needs --allow-insecure",
     lambda b: container(b, "StatefulSet")["args"].remove("--allow-insecure")),
    ("metrics not announced", "do not announce port 9090",
     lambda b: resource(b, "Deployment")["spec"]["template"]["metadata"]["annotations"].pop("prometheus.io/port")),
    ("tls patch aimed at no resource", "'name': 'motionprior-x'} is none of the resources",
     lambda b: b["components"]["tls"]["kustomization"]["patches"][1]["target"].update(name="motionprior-x")),
    ("gRPC probe left on the TLS server", "is a gRPC probe of a TLS server",
     lambda b: b["components"]["tls"]["patches"]["server-tls.yaml"].pop()),
    ("tls patch of a missing field", "cannot be applied",
     lambda b: container(b).pop("startupProbe")),
    ("tls patch missing the shared Deployment", "shared-jobs+tls: Deployment motionprior-completion has no --tls-cert",
     lambda b: b["components"]["tls"]["kustomization"]["patches"][1]["target"].update(kind="StatefulSet")),
    ("components in the wrong order", "shared-jobs must come before tls",
     lambda b: b["kustomization"].update(components=["tls", "shared-jobs"])),
    ("component validate.py does not know", "a component validate.py does not check",
     lambda b: b["component_dirs"].append("ha")),
    ("shared-jobs file not listed", "shared-jobs/hpa.yaml: not listed",
     lambda b: b["components"]["shared-jobs"]["yaml_files"].append("hpa.yaml")),
    ("StatefulSet not deleted", "deletes StatefulSet motionprior-x, none of the resources",
     lambda b: b["components"]["shared-jobs"]["patches"]["delete-statefulset.yaml"]["metadata"].update(
         name="motionprior-x")),
    ("delete patch dropped", "selects 2 workloads",
     lambda b: (b["components"]["shared-jobs"]["kustomization"]["patches"].clear(),
                b["components"]["shared-jobs"]["yaml_files"].remove("delete-statefulset.yaml"))),
    ("job-store env var's Secret key missing", "takes key 'uri' of Secret motionprior-postgres",
     lambda b: shared_container(b)["env"][0]["valueFrom"]["secretKeyRef"].update(key="uri")),
    ("job-store env var missing", "$(MOTIONPRIOR_JOB_STORE) is no env var",
     lambda b: shared_container(b).pop("env")),
    ("SQLite file in the multi-replica Deployment", "needs a StatefulSet of 1 replica",
     lambda b: replace_arg(shared_container(b)["args"], "--job-store=", "--job-store=/tmp/jobs.sqlite")),
    ("Secret's url an SQLite file", "(Secret motionprior-postgres key url: sqlite:/tmp/jobs.sqlite) on disk",
     lambda b: b["secrets"][-1]["stringData"].update(url="sqlite:/tmp/jobs.sqlite")),
    ("job store env var with a literal SQLite path", "on disk needs a StatefulSet",
     lambda b: shared_container(b)["env"].__setitem__(0, {"name": "MOTIONPRIOR_JOB_STORE", "value": "jobs.sqlite"})),
    ("password in the manifest", "has a password in the manifest",
     lambda b: replace_arg(shared_container(b)["args"], "--job-store=",
                           "--job-store=postgresql://mp:hunter2@db/motionprior")),
    ("shared Deployment without its PDB", "motionprior-completion has 3 replicas and no PodDisruptionBudget",
     lambda b: b["components"]["shared-jobs"]["resources"].pop()),
    ("shared PDB blocking drains", "maxUnavailable 0 blocks every node drain",
     lambda b: shared(b, "PodDisruptionBudget")["spec"].update(maxUnavailable=0)),
    ("shared Deployment's CPU limit off the flags", "is not the 4 cores the flags keep busy",
     lambda b: replace_arg(shared_container(b)["args"], "--completion-torch-threads=",
                           "--completion-torch-threads=3")),
    ("shared Deployment's grace period", "shared-jobs shared-jobs/deployment.yaml: terminationGracePeriodSeconds",
     lambda b: shared(b)["spec"]["template"]["spec"].update(terminationGracePeriodSeconds=25)),
    ("shared Deployment's probe", "shared-jobs shared-jobs/deployment.yaml: readinessProbe asks port 50052",
     lambda b: shared_container(b)["readinessProbe"]["grpc"].update(port=50052)),
    ("shared Deployment's misspelt field", "unknown field 'valueFrm'",
     lambda b: shared_container(b)["env"][0].update(valueFrm=shared_container(b)["env"][0].pop("valueFrom"))),
    ("shared Deployment without --job-store", "expected one Deployment on a PostgreSQL job store",
     lambda b: shared_container(b).update(args=[a for a in shared_container(b)["args"]
                                                if not a.startswith("--job-store=")])),
]


def self_test(server_flag_set):
    pristine = load_bundle()
    failures = 0
    if check_bundle(copy.deepcopy(pristine), server_flag_set):
        print("validate.py --self-test: the unbroken manifests already fail; run without --self-test")
        return 1
    for name, expected, breaker in SELF_TESTS:
        broken = copy.deepcopy(pristine)
        breaker(broken)
        errors = check_bundle(broken, server_flag_set)
        if any(expected in e for e in errors):
            print(f"caught    {name}")
        else:
            failures += 1
            print(f"MISSED    {name}: expected an error with {expected!r}, got {errors}")
    print(f"{len(SELF_TESTS) - failures} passed, {failures} failed")
    return 1 if failures else 0


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--server", help="motionprior-server binary whose --help lists the accepted flags")
    parser.add_argument("--self-test", action="store_true", help="check that broken copies are caught")
    options = parser.parse_args()
    # Without the binary, the flags server/main.cc declares (what --help lists).
    if options.server:
        flags, source = server_flags(options.server), f"{options.server} --help"
    else:
        declared = re.findall(r'add_(?:option|flag)\("(--[a-z0-9-]+)', (REPO / "server" / "main.cc").read_text())
        flags, source = set(declared), "server/main.cc"
    if options.self_test:
        return self_test(flags)
    errors = check_bundle(load_bundle(), flags)
    for error in errors:
        print(error)
    print(f"deploy/k8s: {len(errors)} problem(s) (server flags from {source})")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
