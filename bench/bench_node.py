"""Benchmark of the squeal_monitor node over DDS (prints figures; no thresholds).

The real node runs in its own process (``python -m squeal_ros.node_main``, default
parameters: risk from 256 draws, coupled nominal analysis); this script is an independent
rclpy client in another process. Per rate it starts a fresh node, publishes all three
inputs at that rate each for ``--seconds`` (angle of attack as std_msgs/Float64, unstamped;
speed as nav_msgs/Odometry and load as geometry_msgs/WrenchStamped, stamped with the send
time), subscribes to the outputs and /diagnostics, and prints:

* samples sent, and received / assessed / coalesced / lost / late as the node's intake
  status in /diagnostics reports them (sent - received: lost unnoticed in DDS);
* latency median and p99: receipt of squeal/max_growth_rate minus the send time of the
  tick it reflects. Each tick carries its own angle of attack (sent first, speed and load
  constant), whose growth rate is unique and known beforehand from an offline Monitor on
  the same values, so an output names its tick;
* the time from the last input sent to the output reflecting it;
* the node's CPU over the run (utime + stime from /proc/<pid>/stat per wall second; 1.0 = one
  core);

and first, in-process, the median cost of a subscription callback taking in one sample.

    python bench/bench_node.py [--rates 100 500 1000] [--seconds 5] [--domain 11]
"""

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # one core: no BLAS threads

import argparse  # noqa: E402
import platform  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # this checkout's squeal_ros, in-process as in the node's process
NAMESPACE = "/bench_node"
SPEED_M_S, LOAD_N = 5.556, 45000.0
ALPHA_RAD = (0.001, 0.012)  # stable side of alpha_c (13.2 mrad): one distinct growth rate per tick


def alphas(ticks: int) -> np.ndarray:
    return np.linspace(*ALPHA_RAD, ticks)


def growth_rate_table(ticks: int) -> dict[float, int]:
    """max growth rate (dB/s) -> tick, from an offline Monitor on the values the client sends."""
    from squeal_ros.monitor import Monitor

    alpha = alphas(ticks)
    index = np.tile([0, 1, 2], ticks)
    values = np.column_stack([alpha, np.full(ticks, SPEED_M_S), np.full(ticks, LOAD_N)]).reshape(
        -1
    )
    columns, _ = Monitor().process_arrays(1.0 + 1e-4 * np.arange(3 * ticks), index, values)
    rates = columns.max_growth_rate_db_s[
        columns.trigger % 3 == 2
    ]  # after each tick's load: its alpha, speed and load
    table = {float(rate): tick for tick, rate in enumerate(rates[-ticks:])}
    if len(table) != ticks:
        raise SystemExit(
            f"growth rates not distinct over {ALPHA_RAD} rad: {ticks - len(table)} repeated;"
            " change ALPHA_RAD"
        )
    return table


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def start_node() -> subprocess.Popen:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
    }
    command = [
        sys.executable,
        "-m",
        "squeal_ros.node_main",
        "--ros-args",
        "-r",
        f"__ns:={NAMESPACE}",
        "-p",
        "wheel_id:=bench",
        "-p",
        "diagnostics.period_s:=0.25",
    ]
    return subprocess.Popen(
        command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )


def run(rate_hz: float, seconds: float) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import Float64

    ticks = int(rate_hz * seconds)
    table = growth_rate_table(ticks)
    node_process = start_node()
    context = Context()
    rclpy.init(context=context, args=[])
    client = Node("bench_client", namespace=NAMESPACE, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(client)
    received: list[tuple[float, float]] = []  # (monotonic receipt s, max growth rate)
    intake: dict[str, str] = {}
    client.create_subscription(
        Float64,
        "squeal/max_growth_rate",
        lambda m: received.append((time.monotonic(), m.data)),
        1000,
    )

    def diagnostics(array):
        for status in array.status:
            if status.hardware_id == "bench" and status.name.endswith(": intake"):
                intake.clear()
                intake.update({kv.key: kv.value for kv in status.values}, message=status.message)

    client.create_subscription(DiagnosticArray, "/diagnostics", diagnostics, 100)
    alpha_pub = client.create_publisher(Float64, "angle_of_attack", 1000)
    speed_pub = client.create_publisher(Odometry, "odom", 1000)
    load_pub = client.create_publisher(WrenchStamped, "wheel_load", 1000)
    try:
        deadline = time.monotonic() + 60
        while not intake or any(
            p.get_subscription_count() == 0 for p in (alpha_pub, speed_pub, load_pub)
        ):
            executor.spin_once(timeout_sec=0.05)  # the node is up, its subscriptions matched
            if time.monotonic() > deadline or node_process.poll() is not None:
                raise SystemExit(
                    "the node did not come up: "
                    f"{node_process.stderr.read() if node_process.poll() is not None else ''}"
                )
        sent = np.zeros(ticks)
        speed, load = Odometry(), WrenchStamped()
        speed.twist.twist.linear.x, load.wrench.force.z = SPEED_M_S, LOAD_N
        values = alphas(ticks)

        def publish():
            start = time.monotonic() + 0.05
            for tick in range(ticks):
                pause = start + tick / rate_hz - time.monotonic()
                if pause > 0:
                    time.sleep(pause)
                sent[tick] = time.monotonic()
                stamp = client.get_clock().now().to_msg()
                speed.header.stamp = load.header.stamp = stamp
                alpha_pub.publish(Float64(data=float(values[tick])))
                speed_pub.publish(speed)
                load_pub.publish(load)

        cpu_before, wall_before = cpu_seconds(node_process.pid), time.monotonic()
        publisher = threading.Thread(target=publish)
        publisher.start()
        while publisher.is_alive():
            executor.spin_once(timeout_sec=0.01)
        publisher.join()
        settle = time.monotonic() + 1.0
        while time.monotonic() < settle:
            executor.spin_once(timeout_sec=0.01)
        cpu = (cpu_seconds(node_process.pid) - cpu_before) / (time.monotonic() - wall_before - 1.0)
        intake.clear()
        deadline = time.monotonic() + 5
        while (
            not intake and time.monotonic() < deadline
        ):  # a fresh intake status after the last sample
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.shutdown()
        client.destroy_node()
        rclpy.try_shutdown(context=context)
        node_process.send_signal(signal.SIGINT)
        node_process.wait(timeout=30)
    matched = [(at, table[rate]) for at, rate in received if rate in table]
    latency = np.array([at - sent[tick] for at, tick in matched])
    last = [at for at, tick in matched if tick == ticks - 1]
    return {
        "rate_hz": rate_hz,
        "sent": 3 * ticks,
        "intake": intake,
        "outputs": len(received),
        "unmatched": len(received) - len(matched),
        "latency_ms": (1e3 * np.median(latency), 1e3 * np.percentile(latency, 99))
        if len(latency)
        else (np.nan, np.nan),
        "last_output_ms": 1e3 * (last[0] - sent[-1]) if last else np.nan,
        "cpu_cores": cpu,
    }


def intake_cost(repeats: int = 20000) -> dict[str, float]:
    """Median cost (us) of a subscription callback taking in one serialised sample, per input
    type, in-process."""
    import rclpy
    from rclpy.context import Context
    from rclpy.serialization import serialize_message

    from squeal_ros.node import SquealMonitorNode, _message_class

    context = Context()
    rclpy.init(context=context, args=[])
    node = SquealMonitorNode(context=context)
    costs = {}
    try:
        callbacks = {sub.topic_name: sub.callback for sub in node.subscriptions}
        for topic, type_name in (
            ("/angle_of_attack", "std_msgs/msg/Float64"),
            ("/odom", "nav_msgs/msg/Odometry"),
            ("/wheel_load", "geometry_msgs/msg/WrenchStamped"),
        ):
            data, callback, runs = (
                serialize_message(_message_class(type_name)()),
                callbacks[topic],
                [],
            )
            for _ in range(5):
                start = time.perf_counter()
                for _ in range(repeats // 5):
                    callback(data)
                runs.append((time.perf_counter() - start) / (repeats // 5) * 1e6)
                node._intake.pending.clear()
            costs[type_name] = float(np.median(runs))
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return costs


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--rates",
        type=float,
        nargs="+",
        default=[100.0, 500.0, 1000.0],
        help="rates per input (Hz)",
    )
    parser.add_argument("--seconds", type=float, default=5.0, help="duration per rate (s)")
    parser.add_argument(
        "--domain",
        type=int,
        default=None,
        help="ROS_DOMAIN_ID (default: the environment's, else 11)",
    )
    options = parser.parse_args()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(
        options.domain if options.domain is not None else os.environ.get("ROS_DOMAIN_ID", "11")
    )
    from rclpy.utilities import get_rmw_implementation_identifier

    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, "
        f"{get_rmw_implementation_identifier()}, ROS_DOMAIN_ID {os.environ['ROS_DOMAIN_ID']}; "
        f"{options.seconds:g} s per rate"
    )
    print(
        "taking in one sample (callback, in-process): "
        + ", ".join(f"{t.rsplit('/', 1)[1]} {us:.1f} us" for t, us in intake_cost().items())
    )
    print(
        "rate/input  sent  received assessed coalesced lost late | outputs unmatched"
        " | latency median  p99 | last output | node CPU"
    )
    for rate in options.rates:
        r = run(rate, options.seconds)
        i = r["intake"]
        print(
            f"{r['rate_hz']:7.0f} Hz {r['sent']:6d} {i.get('samples.received', '?'):>8} "
            f"{i.get('samples.assessed', '?'):>8} "
            f"{i.get('samples.coalesced', '?'):>9} {i.get('samples.lost', '?'):>4} "
            f"{i.get('samples.late', '?'):>4} | "
            f"{r['outputs']:7d} {r['unmatched']:9d} | "
            f"{r['latency_ms'][0]:9.1f} ms {r['latency_ms'][1]:5.1f} ms | "
            f"{r['last_output_ms']:8.1f} ms | {r['cpu_cores']:.2f} cores"
        )
        if i.get("message", "").startswith("overload"):
            print(f"           /diagnostics: {i['message']}")


if __name__ == "__main__":
    main()
