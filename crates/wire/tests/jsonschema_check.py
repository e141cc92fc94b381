#!/usr/bin/env python3
"""Validates sample MCAP topic messages against their JSON Schemas with python `jsonschema`
(run by tests/topics.rs).

stdin: {"topics": [{"name": TOPIC, "schema": SCHEMA_TEXT, "valid": [MSG...], "invalid": [MSG...]}]}
Every "valid" message must validate and every "invalid" one must not. Prints "ok" and exits 0,
or lists the failures and exits 1. Exits 2 when jsonschema is missing: the test must fail.
"""

import json
import sys

try:
    import jsonschema
except ImportError as exc:  # pragma: no cover - the failure path is the point
    sys.stderr.write(
        f"python jsonschema is not installed ({exc}); install it with `pip install jsonschema`\n"
    )
    sys.exit(2)


def main():
    req = json.load(sys.stdin)
    failures = []
    for topic in req["topics"]:
        schema = json.loads(topic["schema"])
        cls = jsonschema.validators.validator_for(schema)
        cls.check_schema(schema)
        validator = cls(schema)
        for msg in topic["valid"]:
            errors = [e.message for e in validator.iter_errors(msg)]
            if errors:
                failures.append(f"{topic['name']}: valid message rejected: {errors}")
        for msg in topic["invalid"]:
            if validator.is_valid(msg):
                failures.append(f"{topic['name']}: invalid message accepted: {msg}")
    if failures:
        sys.stderr.write("\n".join(failures) + "\n")
        sys.exit(1)
    print("ok")


if __name__ == "__main__":
    main()
