"""What the Cyclone DDS peers of the tests share: starting the suite (launch_scripts/suite.sh on
config/planar3r.yaml) in its own process group and stopping it however the peer ends, and the
reliable XCDR1 QoS the peers read and write with."""
import contextlib, os, signal, subprocess, sys

from cyclonedds.core import Policy, Qos

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def reliable(depth, max_blocking_ns=1_000_000_000):
    """Reliable, keep last `depth`, CDR version 1 (what RustDDS and rmw_cyclonedds_cpp speak)."""
    return Qos(Policy.Reliability.Reliable(max_blocking_time=max_blocking_ns), Policy.History.KeepLast(depth),
               Policy.DataRepresentation(use_cdrv0_representation=True))


@contextlib.contextmanager
def running_suite(domain, log_name):
    """Yields (suite process, log path); the suite is stopped on leaving, also after SIGTERM."""
    # SIGTERM (from `timeout`) must still run the clean-up below, or the suite outlives us.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    log_path = os.path.join(ROOT, "target", log_name)
    with open(log_path, "w") as log:
        suite = subprocess.Popen(["bash", os.path.join(ROOT, "launch_scripts", "suite.sh"), os.path.join(ROOT, "config", "planar3r.yaml")],
                                 env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        yield suite, log_path
    finally:
        os.killpg(suite.pid, signal.SIGTERM)
        try:
            suite.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(suite.pid, signal.SIGKILL)
