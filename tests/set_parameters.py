#!/usr/bin/env python3
"""Sets parameters of a running node as a Jazzy user's tools do (rclpy on Fast DDS, the node's
rcl_interfaces/SetParameters service), for the process tests' run-time changes.

  set_parameters.py DOMAIN NODE NAME:=VALUE...
  set_parameters.py DOMAIN NODE --stdin

VALUE is a number, a list of numbers `[1.0, 2.0]`, true or false. All go in one request (the
suite's nodes take what was set on their next cycle, usually the same one). Prints one line per
parameter, `NAME: set` or `NAME: refused: REASON`, and exits 0 when every one was set, 1 when
one was refused, 2 when the service did not answer. With --stdin it stays, prints `ready` once
the service is there, and takes one line at a time, its assignments separated by tabs,
answering each with its lines and `end CODE`: a test's changes then take milliseconds, not an
rclpy start-up each."""
import ast, os, sys

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters


def value_of(text):
    v = ast.literal_eval(text.replace("true", "True").replace("false", "False"))
    if isinstance(v, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v)
    if isinstance(v, (int, float)):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(v))
    if isinstance(v, list) and all(isinstance(x, (int, float)) for x in v):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=[float(x) for x in v])
    raise ValueError(f"not a number, a list of numbers or a bool: {text}")


def main():
    if len(sys.argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    domain, node_name = int(sys.argv[1]), sys.argv[2].strip("/")
    rclpy.init(domain_id=domain)
    node = rclpy.create_node("set_parameters_peer")
    client = node.create_client(SetParameters, f"/{node_name}/set_parameters")
    if sys.argv[3:] != ["--stdin"]:
        return set_all(node, client, sys.argv[3:])
    if not client.wait_for_service(timeout_sec=10.0):
        print(f"no /{node_name}/set_parameters", flush=True)
        return 2
    print("ready", flush=True)
    for line in sys.stdin:
        print(f"end {set_all(node, client, line.rstrip(chr(10)).split(chr(9)))}", flush=True)
    return 0


def set_all(node, client, assignments, timeout=10.0):
    """One request with every NAME:=VALUE of `assignments`; prints each result; the exit code."""
    params = []
    for arg in assignments:
        name, text = arg.split(":=", 1)
        params.append(Parameter(name=name, value=value_of(text)))
    if not client.wait_for_service(timeout_sec=timeout):
        print("no answer: the service is not there", flush=True)
        return 2
    future = client.call_async(SetParameters.Request(parameters=params))
    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    result = future.result() if future.done() else None
    if result is None or len(result.results) != len(params):
        print(f"no answer within {timeout} s", flush=True)
        return 2
    for p, r in zip(params, result.results):
        print(f"{p.name}: set" if r.successful else f"{p.name}: refused: {r.reason}", flush=True)
    return 0 if all(r.successful for r in result.results) else 1


if __name__ == "__main__":
    code = main()
    # Not rclpy.shutdown() here: a plain exit is enough for a one-shot and never hangs.
    os._exit(code)
