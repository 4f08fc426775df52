"""What every graph node shares: checked parameters, stamps, message helpers, a main loop."""
from __future__ import annotations

import dataclasses
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import rclpy
import rclpy.exceptions
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from interfaces import settings, wire
from interfaces.config import ConfigError
from interfaces.ros import contract as c
from interfaces.ros_env import KILL_AT_ENV
from interfaces.scheduling import MAX_PRIORITY, set_fair_slice, set_fifo
from interfaces.units import NS_PER_S

PARAMETER_ERRORS = (rclpy.exceptions.InvalidParameterTypeException,
                    rclpy.exceptions.InvalidParameterValueException,
                    rclpy.exceptions.ParameterException)


def stamp_msg(ns: int) -> Time:
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def _descriptor(f: dataclasses.Field, kind: int | None):
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    s = settings.spec(f)
    desc = ParameterDescriptor(name=f.name, description=s["description"], read_only=True)
    if kind is not None:
        desc.type = kind
    lo, hi = s["lo"], s["hi"]
    if lo is not None and hi is not None and not isinstance(f.default, (list, tuple)):
        if isinstance(f.default, bool):
            pass
        elif isinstance(f.default, int):
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
        else:
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                            to_value=float(hi), step=0.0)]
    if s["choices"] is not None:
        desc.additional_constraints = "one of: " + ", ".join(repr(c) for c in s["choices"])
    return desc


def _empty_array_type(f: dataclasses.Field):
    from rclpy.parameter import Parameter

    element = settings.spec(f)["element"]
    return {float: Parameter.Type.DOUBLE_ARRAY, int: Parameter.Type.INTEGER_ARRAY,
            str: Parameter.Type.STRING_ARRAY, bool: Parameter.Type.BOOL_ARRAY}[element]


def declare_settings(node: Node, cls, defaults: dict | None = None):
    """Declare one read-only parameter per field of the settings class ``cls``
    (interfaces.settings), with the field's default (or ``defaults[name]``, a default that
    comes from a file, e.g. the plant file's), description and range in its descriptor, and
    return the instance built from the values; a value outside the field's allowed values is a
    ConfigError naming the node, the parameter and what is allowed (checked before rclpy's own
    range check, which would say less)."""
    defaults = defaults or {}
    overrides = getattr(node, "_parameter_overrides", {})
    values = {}
    for f in dataclasses.fields(cls):
        where = f"node '{node.get_name()}': parameter '{f.name}'"
        default = defaults.get(f.name, f.default)
        if f.name in overrides:
            settings.check_value(where, f, overrides[f.name].value)
        empty = isinstance(default, tuple) and not default
        kind = _empty_array_type(f) if empty else None
        descriptor = _descriptor(f, kind.value if kind is not None else None)
        value = node.declare_parameter(f.name, kind if empty else
                                       (list(default) if isinstance(default, tuple) else default),
                                       descriptor).value
        values[f.name] = settings.check_value(where, f, () if value is None else value)
    return cls(**values)


def joint_state_cdr(ns: int, position: Sequence[float], velocity: Sequence[float] = (),
                    effort: Sequence[float] = (), names: Sequence[str] = c.JOINT_NAMES) -> bytes:
    """A serialised sensor_msgs/JointState in the base frame (a publisher sends the bytes)."""
    return wire.encode_joint_state(ns, position, velocity, effort, names, c.BASE_FRAME)


def torque_cdr(ns: int, torque_nm: float | None) -> bytes:
    """A torque (proposal or command) for the arm joint, stamped with its estimate's stamp:
    a serialised JointState, name [arm_joint], effort [torque_nm] (None: an empty effort, no
    valid torque)."""
    return wire.encode_joint_state(ns, effort=() if torque_nm is None else (torque_nm,),
                                   names=(c.ARM_JOINT_NAME,))


def subscribe_decoded(node: Node, topic: c.Topic, decode: Callable[[bytes], Any],
                      callback: Callable[[Any], None],
                      on_liveliness: Callable[[int], None] | None = None):
    """A subscription that reads the topic's bytes with ``decode`` (interfaces.wire), skipping
    rclpy's message objects; a malformed message is dropped, counted in
    ``node.malformed_messages`` and logged. ``on_liveliness(alive)`` is told how many of the
    topic's writers are alive whenever that changes (a writer's process gone: within its
    liveliness lease, contract.LIVELINESS_LEASE_S)."""
    def on_bytes(data: bytes) -> None:
        try:
            msg = decode(data)
        except wire.WireError as exc:
            node.malformed_messages = getattr(node, "malformed_messages", 0) + 1
            node.get_logger().warning(f"{topic.name}: malformed message dropped ({exc})",
                                      throttle_duration_sec=1.0)
            return
        callback(msg)

    events = None
    if on_liveliness is not None:
        from rclpy.event_handler import SubscriptionEventCallbacks

        events = SubscriptionEventCallbacks(
            liveliness=lambda info: on_liveliness(int(info.alive_count)))
    return node.create_subscription(topic.type, topic.name, on_bytes, topic.qos, raw=True,
                                    event_callbacks=events)


def diagnostics(ns: int, name: str, values: dict, level: int = DiagnosticStatus.OK,
                message: str = "ok") -> DiagnosticArray:
    """A DiagnosticArray stamped ns with one status: the node ``name``, the contract's one
    hardware id, one scalar per key (floats to 6 significant digits; a sequence is refused:
    give each element its own key)."""
    def text(key, value) -> str:
        if isinstance(value, (list, tuple, dict, set)) or getattr(value, "ndim", 0) > 0:
            raise TypeError(f"diagnostic key {key!r}: one scalar per key, got {value!r}")
        return f"{value:.6g}" if isinstance(value, float) else str(value)

    msg = DiagnosticArray(status=[DiagnosticStatus(
        level=bytes([level]) if isinstance(level, int) else level, name=name, message=message,
        hardware_id=c.HARDWARE_ID,
        values=[KeyValue(key=k, value=text(k, v)) for k, v in values.items()])])
    msg.header.stamp = stamp_msg(ns)
    return msg


@dataclass(frozen=True)
class SpinParameters:
    """What every node of the graph takes besides its own parameters."""
    realtime_priority: int = settings.setting(
        0, "SCHED_FIFO priority of every thread of the node (real-time runs); 0: normal "
        "priority", lo=0, hi=MAX_PRIORITY)
    fair_slice_us: float = settings.setting(
        0.0, "at normal priority: the scheduler slice (µs) every thread of the node asks for "
        "(Linux >= 6.12); a short one lets the node preempt a longer-sliced task when its "
        "input wakes it (real-time runs); 0: the kernel's default", lo=0.0, hi=100_000.0)


def make_executor(context=None):
    """rclpy's EventsExecutor: ~4x less overhead per callback than SingleThreadedExecutor."""
    from rclpy.experimental import EventsExecutor

    return EventsExecutor(context=context)


def reject_unknown_parameters(node: Node) -> None:
    """A parameter given to the node (a --params-file) that it never declared is a typo: say so."""
    given = set(getattr(node, "_parameter_overrides", {}))
    builtin = {"use_sim_time", "start_type_description_service"}
    unknown = sorted(given - set(node._parameters) - builtin)
    if unknown:
        raise ConfigError(f"node '{node.get_name()}': unknown parameter '{unknown[0]}' (known: "
                          f"{', '.join(sorted(set(node._parameters) - builtin))})")


def freeze_start_up_objects() -> None:
    """Move everything allocated at start-up (modules, CasADi functions) out of the garbage
    collector's view, so its periodic full passes stay short while the node runs."""
    import gc

    gc.collect()
    gc.freeze()


def serve_matches(node: Node) -> None:
    """The service ``<node>/matched``: how many readers each of the node's writers has matched
    and how many writers each of its readers has, as JSON {"pub": {topic: count}, "sub":
    {topic: count}} in the Trigger's message. The graph a node sees says which endpoints exist,
    not which ones have matched: a volatile writer never sends a reader the samples it
    published before the two matched, and a reader that matched a writer only after its first
    sample gets that sample, and the ones after it, only once a heartbeat has it resent (in
    lockstep that can be after the plant's watchdog has stepped on). So the launcher starts
    the plant only once every endpoint has matched all of its topic's others."""
    import json

    from std_srvs.srv import Trigger

    def answer(_request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success = True
        response.message = json.dumps(
            {"pub": {pub.topic_name: pub.get_subscription_count()
                     for pub in list(node.publishers)},
             "sub": {sub.topic_name: sub.get_publisher_count()
                     for sub in list(node.subscriptions)}})
        return response

    node.create_service(Trigger, f"~/{c.MATCHED_SERVICE}", answer)


def start_spinning(node: Node):
    """The executor for a node just built: unknown parameters refused, start-up objects frozen,
    its endpoints' matches served (serve_matches), and, if the parameter
    realtime_priority is set (real-time runs), SCHED_FIFO at that priority for every thread
    (see interfaces.scheduling); where that is not permitted the node says why and runs at
    normal priority. At normal priority, fair_slice_us asks for that slice."""
    spin = declare_settings(node, SpinParameters)
    priority = spin.realtime_priority
    reject_unknown_parameters(node)
    serve_matches(node)
    executor = make_executor(node.context)
    executor.add_node(node)
    freeze_start_up_objects()
    fifo = False
    if priority:
        try:
            threads = set_fifo(priority)
            node.realtime_priority, fifo = priority, True
            node.get_logger().info(f"real-time scheduling: SCHED_FIFO {priority} "
                                   f"({threads} threads)")
        except PermissionError as exc:
            node.get_logger().warning(f"real-time scheduling: {exc}; running at normal priority")
    if spin.fair_slice_us and not fifo:
        try:        # at normal priority (asked, or FIFO not granted): a short slice instead
            threads = set_fair_slice(spin.fair_slice_us)
            node.get_logger().info(f"scheduling: SCHED_OTHER, slice {spin.fair_slice_us:g} µs "
                                   f"({threads} threads)")
        except OSError as exc:
            node.get_logger().warning(f"scheduling: {exc}; the kernel's default slice")
    return executor


def arm_self_kill(node: Node, at_s: float) -> None:
    """The launcher's kill of a lockstep run, made exact: the process SIGKILLs itself on the
    first /clock at or past ``at_s`` (simulated), so the node answers every period before it
    and none after, however far a loaded launcher lags behind the clock."""
    import os

    def on_clock(msg) -> None:
        if msg.clock.sec + msg.clock.nanosec * 1e-9 >= at_s - 1e-9:
            os.kill(os.getpid(), signal.SIGKILL)

    node.create_subscription(c.CLOCK.type, c.CLOCK.name, on_clock, c.CLOCK.qos)


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Create the node, spin until SIGINT/SIGTERM; a ConfigError is one line and exit 2. The
    process ends here (``end_node_process``), with the exit code."""
    import os
    import traceback

    stop = {"flag": False}
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    node = executor = None
    code = 1
    try:
        node = factory()
        if os.environ.get(KILL_AT_ENV):
            arm_self_kill(node, float(os.environ[KILL_AT_ENV]))
        executor = start_spinning(node)
        while not stop["flag"] and rclpy.ok() and not getattr(node, "finished", False):
            executor.spin_once(timeout_sec=0.1)
        code = 0
    except ConfigError as exc:
        print(f"furuta: {exc}", file=sys.stderr, flush=True)
        code = 2
    except PARAMETER_ERRORS as exc:    # e.g. a wrong type in a --params-file
        print(f"furuta: node parameter: {exc}", file=sys.stderr, flush=True)
        code = 2
    except BaseException:              # a bug: its traceback, then exit 1
        traceback.print_exc()
        code = 1
    finally:
        watch_exit()
        end_node_process(node, executor, code)
    return code


EXIT_HANG_S = 12.0     # wall: a shutdown taking longer prints every thread's stack and exits 1


def watch_exit() -> None:
    """For a node process about to exit: should the exit hang, the log gets every thread's
    stack after EXIT_HANG_S (before the launcher's SIGKILL) and the process exits 1."""
    import faulthandler

    faulthandler.dump_traceback_later(EXIT_HANG_S, exit=True)


FLUSH_S = 4.0          # wall: at exit, how long the node's writers wait for their readers


def flush_publishers(node, timeout_s: float = FLUSH_S) -> bool:
    """Wait until every reader acknowledged every writer's samples (timeout_s in all): a
    writer destroyed with samples in flight drops them, and a recorder that lags on a busy
    machine would lose the run's tail. True if all were acknowledged."""
    import time

    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout_s
    return all(pub.wait_for_all_acked(Duration(seconds=max(0.0, deadline - time.monotonic())))
               for pub in list(node.publishers))


def withdraw_readers(node) -> None:
    """Destroy the node's subscriptions: each reader's removal is announced to its writers,
    which then stop waiting for its acknowledgements. A process that leaves with its readers
    matched holds every peer writer to them in flush_publishers until its timeout (a writer
    cannot tell a reader that is slow from one that is gone): the supervisor waited FLUSH_S
    at every run's end for the plant, which had finished with the last command in flight."""
    for sub in list(node.subscriptions):
        node.destroy_subscription(sub)


def _flush_and_stop(node, executor) -> None:
    """The executor stopped (it holds the node's handles), the readers withdrawn, then the
    writers flushed."""
    if executor is not None:
        try:
            if node is not None:
                executor.remove_node(node)
            executor.shutdown(timeout_sec=2.0)
        except Exception:  # an executor that is already gone needs no shutdown
            pass
    if node is not None and rclpy.ok():
        try:
            withdraw_readers(node)
            flush_publishers(node)
        except Exception:  # a context already shut down has nothing left to deliver
            pass


def end_node_process(node, executor, code: int) -> None:
    """A node process's end: its executor stopped, its readers withdrawn and its writers
    flushed (every reader has acknowledged every sample), then the process exits with
    ``code`` without destroying the node: rclpy's ``destroy_node`` can hang there inside
    rcl/Fast DDS, holding the GIL (seen in the supervisor, after the run's data was
    complete), and a process about to exit has nothing left for it to do; the peers see the
    participant go when its lease runs out (its readers, withdrawn, they see go at once)."""
    import os

    _flush_and_stop(node, executor)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def close_node(node, executor) -> None:
    """For a node that lives on in its process (tests, tools): writers flushed, then the node
    taken out of its executor and the executor shut down, then the node destroyed, then rclpy:
    destroying a node an executor still holds can hang the process at exit."""
    _flush_and_stop(node, executor)

    def teardown() -> None:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()

    import threading

    done = threading.Thread(target=teardown, name="teardown", daemon=True)
    done.start()
    done.join(3.0)     # a hang in destroy_node (see end_node_process) leaves the caller going
