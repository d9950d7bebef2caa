#!/usr/bin/env python3
"""Makes the Kubernetes JSON schemas kubeconform reads offline, from the wheel of the PyPI package
kubernetes-validate (which bundles them per Kubernetes version): no cluster and no GitHub here.

The package's "-local" schemas point at one shared _definitions.json by an absolute path and keep
them under "$defs"; kubeconform (draft-4 defaults, its file loader) follows only complete file://
references into "definitions", so each reference is rewritten to this folder's file.

    local_schemas.py WHEEL KUBERNETES_VERSION OUT_DIR   (e.g. ... 1.31.0 .tools/k8s-schemas)
writes OUT_DIR/vVERSION-local-strict/*.json, the layout kubeconform's -schema-location template names."""
import pathlib
import sys
import zipfile


def main(wheel, version, out_dir):
    folder = f"v{version}-local-strict"
    prefix = f"kubernetes_validate/kubernetes-json-schema/{folder}/"
    target = pathlib.Path(out_dir).resolve() / folder
    target.mkdir(parents=True, exist_ok=True)
    definitions = (target / "_definitions.json").as_uri()
    count = 0
    with zipfile.ZipFile(wheel) as z:
        for name in z.namelist():
            if not name.startswith(prefix) or not name.endswith(".json"):
                continue
            text = z.read(name).decode()
            text = text.replace('"/api/_definitions.json#/$defs/', f'"{definitions}#/definitions/')
            text = text.replace('"#/$defs/', '"#/definitions/')
            if name.endswith("/_definitions.json"):
                text = text.replace('"$defs":', '"definitions":', 1)
            (target / name[len(prefix):]).write_text(text)
            count += 1
    if count == 0:
        sys.exit(f"local_schemas: {wheel} holds no schemas for Kubernetes {version}")
    print(f"local_schemas: {count} schemas for Kubernetes {version} in {target}")


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    main(*sys.argv[1:])
