#!/usr/bin/env python3
"""Validates summary.json files against docs/summary.schema.json (Debian python3-jsonschema).

usage: validate_summary.py SCHEMA SUMMARY [SUMMARY ...]; exit 0 when every file is valid.
"""
import json
import sys

import jsonschema


def main(argv):
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    with open(argv[1], encoding="utf-8") as f:
        schema = json.load(f)
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    bad = 0
    for path in argv[2:]:
        with open(path, encoding="utf-8") as f:
            summary = json.load(f)
        errors = sorted(validator.iter_errors(summary), key=lambda e: list(e.path))
        for e in errors:
            where = "/".join(str(p) for p in e.path) or "(top level)"
            print(f"{path}: {where}: {e.message}", file=sys.stderr)
        bad += 1 if errors else 0
        print(f"{path}: {'INVALID' if errors else 'valid'}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
