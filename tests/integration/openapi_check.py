#!/usr/bin/python3
"""Validates JSON against api/openapi.yaml: every example of the spec against its schema, and
documents the server really answered against the schema they claim.

  openapi_check.py SPEC [Schema=document.json ...]

Exit 0 when everything validates; each failure is printed. Needs Debian's python3-yaml and
python3-jsonschema (scripts/setup.sh installs them)."""
import json
import sys

import jsonschema
import yaml


def main(argv):
    spec_path, documents = argv[1], argv[2:]
    with open(spec_path) as f:
        spec = yaml.safe_load(f)
    # OpenAPI 3.1 schemas are JSON Schema 2020-12; $refs point into the spec itself.
    registry_root = dict(spec)

    def validator(schema):
        resolver = jsonschema.RefResolver("", registry_root)
        return jsonschema.Draft202012Validator(schema, resolver=resolver)

    failures = []
    checked = 0
    for path, operations in spec["paths"].items():
        for method, operation in operations.items():
            if method not in ("get", "post", "put", "patch", "delete"):
                continue  # path-level parameters, summaries
            body = operation.get("requestBody", {}).get("content", {})
            for media, content in body.items():
                for name, example in content.get("examples", {}).items():
                    checked += 1
                    for error in validator(content["schema"]).iter_errors(example["value"]):
                        failures.append(f"{method.upper()} {path} example {name}: {error.message}")
    for argument in documents:
        schema_name, document_path = argument.split("=", 1)
        schema = {"$ref": f"#/components/schemas/{schema_name}"}
        with open(document_path) as f:
            document = json.load(f)
        checked += 1
        for error in validator(schema).iter_errors(document):
            where = "/".join(str(p) for p in error.absolute_path)
            failures.append(f"{document_path} as {schema_name} at /{where}: {error.message}")
    for failure in failures:
        print("openapi:", failure)
    print(f"openapi: {checked} documents checked, {len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
