"""The launcher's own node: it watches the graph come up (against the contract's node table),
starts the plant, and follows simulated time for progress and timed faults."""
from __future__ import annotations

import json

from interfaces.ros import contract as c
from interfaces.units import ns_from_stamp
from ros_ws.graph.network import discovery_environment

STALL_S = 60.0                # a node not yet up that has used no CPU for this long is stuck
CONNECT_LIMIT_S = 1800.0      # however busy the machine: the start-up wait's hard limit
START_TIMEOUT_S = 30.0
ANSWER_TIMEOUT_S = 1.0        # a node's answer on its matches (asked again on the next pass)


class LaunchError(RuntimeError):
    """The graph could not run; the message says which node and why."""


class Probe:
    """A node in the run's domain. ``sim_ns`` is the latest simulated time seen: from the
    plant's diagnostics (once a simulated second) and, with ``follow_clock`` (timed faults),
    from /clock."""

    def __init__(self, env: dict, follow_clock: bool,
                 sensors: tuple[str, ...] = c.EVERY_SENSOR,
                 observers: tuple[str, ...] = ()) -> None:
        import rclpy
        from rclpy.node import Node

        self._rclpy = rclpy
        self.context = rclpy.Context()
        with discovery_environment(env):
            rclpy.init(context=self.context, domain_id=int(env["ROS_DOMAIN_ID"]))
            self.node = Node("launcher", context=self.context)
        self.sim_ns = 0
        self.sensors = sensors           # the rig's: its graph has their topics only
        self.observers = observers       # tools beside the graph whose readers count too
        self.own_subscriptions = [c.DIAGNOSTICS]
        self.node.create_subscription(c.DIAGNOSTICS.type, c.DIAGNOSTICS.name,
                                      self._on_diagnostics, c.DIAGNOSTICS.qos)
        if follow_clock:
            self.own_subscriptions.append(c.CLOCK)
            self.node.create_subscription(c.CLOCK.type, c.CLOCK.name, self._on_clock,
                                          c.CLOCK.qos)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._match_clients: dict = {}

    def _on_diagnostics(self, msg) -> None:
        if msg.status and msg.status[0].name == "plant":
            self.sim_ns = ns_from_stamp(msg.header.stamp)

    def _on_clock(self, msg) -> None:
        self.sim_ns = max(self.sim_ns, ns_from_stamp(msg.clock))

    @property
    def sim_s(self) -> float:
        return self.sim_ns / 1e9

    def spin(self, timeout_s: float) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def catch_up(self, most: int = 200) -> None:
        """Take every message already waiting (spin_once takes one), so that ``sim_s`` is the
        plant's clock now and not a period a loaded launcher has yet to read."""
        for _ in range(most):
            before = self.sim_ns
            self.executor.spin_once(timeout_sec=0.0)
            if self.sim_ns == before:
                break

    def _expected(self, nodes: list[str]) -> dict[tuple[str, str], int]:
        expected = c.expected_connections([*nodes, *self.observers], self.sensors)
        for topic in self.own_subscriptions:
            expected[("sub", topic.name)] = expected.get(("sub", topic.name), 0) + 1
        return expected

    def missing_connections(self, nodes: list[str]) -> list[tuple[str, str, int]]:
        """(kind, topic, expected count) not yet seen for a graph of ``nodes`` (this node's own
        subscriptions counted in)."""
        count = {"pub": self.node.count_publishers, "sub": self.node.count_subscribers}
        return [(kind, name, n) for (kind, name), n in sorted(self._expected(nodes).items())
                if count[kind](name) < n]

    def nodes_not_up(self, nodes: list[str]) -> list[str]:
        """The nodes of ``nodes`` that the graph does not show yet with every topic the
        contract's node table gives them (a node makes its topics once it is ready)."""
        seen = set(self.node.get_node_names())
        table = c.node_topics(self.sensors)
        down = []
        for name in nodes:
            if name not in seen:
                down.append(name)
                continue
            entry = table[name]
            try:
                pubs = {n for n, _ in self.node.get_publisher_names_and_types_by_node(name, "/")}
                subs = {n for n, _ in
                        self.node.get_subscriber_names_and_types_by_node(name, "/")}
            except Exception:          # it went away between the two graph queries
                down.append(name)
                continue
            want_pubs = {"/" + t.name.lstrip("/") for t in entry.publishes}
            want_subs = {"/" + t.name.lstrip("/") for t in entry.subscribes}
            if not (want_pubs <= pubs and want_subs <= subs):
                down.append(name)
        return down

    def unmatched(self, nodes: list[str]) -> list[tuple[str, str, str, int, int]]:
        """(node, "pub" | "sub", topic, matched, expected) for every writer of ``nodes`` that has
        not yet matched every reader of its topic (this node's own counted in) and every reader
        not yet every writer, as the nodes' endpoints count them (interfaces.ros.node.
        serve_matches; a node that does not answer yet counts none). The graph shows an
        endpoint before the others have matched it: discovery goes on in the background, for
        seconds on a busy machine (the recorder is niced). What a writer publishes before it
        knows a reader never reaches that reader (volatile durability); a reader that knows a
        writer late gets its first samples only when a later heartbeat has them resent. The
        recorder serves no matches: off the loop, it only gets its first samples late.

        The counts are numbers, not names: another reader can stand in for the recorder's. A
        tool that reads the graph's topics (the live view) is therefore declared as one of
        the run's ``observers`` and its readers are counted in; one that is not declared can
        let the plant start before the recorder is matched: the recorder then reports what
        it lost from the streams it heard from, and the run the streams written every period
        that it never heard from (session.streams_never_recorded)."""
        expected = self._expected(nodes)
        unmatched = []
        for name in nodes:
            if name == "recorder":
                continue
            matched = self._matches(name)
            for kind, other in (("pub", "sub"), ("sub", "pub")):
                for topic in c.node_endpoints(name, nodes, self.sensors)[kind]:
                    want = expected.get((other, topic.name), 0)
                    have = matched.get(kind, {}).get(c.absolute_name(topic), 0)
                    if have < want:
                        unmatched.append((name, kind, topic.name, have, want))
        return unmatched

    def _matches(self, name: str) -> dict:
        """The node's answer ({"pub": ..., "sub": ...}); {} while it does not answer."""
        from std_srvs.srv import Trigger

        client = self._match_clients.get(name)
        if client is None:
            client = self.node.create_client(Trigger, f"/{name}/{c.MATCHED_SERVICE}")
            self._match_clients[name] = client
        if not client.service_is_ready():
            return {}
        future = client.call_async(Trigger.Request())
        self.executor.spin_until_future_complete(future, timeout_sec=ANSWER_TIMEOUT_S)
        if not future.done() or future.result() is None:
            client.remove_pending_request(future)
            return {}
        return json.loads(future.result().message)

    def start_plant(self) -> None:
        """Start the plant stepping, or resume it from a hold (plant/start)."""
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, c.START_SERVICE)
        if not client.wait_for_service(timeout_sec=START_TIMEOUT_S):
            raise LaunchError(f"node 'plant' never offered {c.START_SERVICE}")
        future = client.call_async(Trigger.Request())
        self.executor.spin_until_future_complete(future, timeout_sec=START_TIMEOUT_S)
        answer = future.result() if future.done() else None
        if answer is None or not answer.success:
            raise LaunchError(f"node 'plant' did not start on {c.START_SERVICE}: "
                              f"{answer.message if answer else 'no answer'}")

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)
