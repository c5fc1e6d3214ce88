"""Who must be listening before a node starts a stream it cannot repeat (no ROS).

A node that replays a recording (``marker_replay``, ``bag_play``) publishes each message once;
whatever is published before a listener has matched is lost to it. Such a node is told which
nodes must have matched which of its topics before it starts, as a list of requirements:

- ``"recorder"``: that node on every topic the publisher has;
- ``"anfis_ik:left_wrist/target,right_wrist/target"``: that node on those topics.

Topic names are resolved by the publishing node (relative ones in its namespace); node names
are plain names, or fully qualified (``/nao2/recorder``) to tell two namespaces apart. Counts
of subscribers would not do: a viewer (Foxglove on ``mocap/markers``) would stand in for the
recorder; names say who is missing.

The same node can also wait for links of the chain that it does not publish itself, as
``"TOPIC=NODE,NODE"`` (``"cpg/joint_commands=mujoco_bridge,recorder"``): each named node has a
subscription on that topic, in the node's own view of the graph. The launch scripts hand the
whole chain's gate to the node that plays the demonstration this way: one process fewer, and no
probe joining and leaving the graph while the robot's side streams (the ~0.33 s stalls of the
bridge's ``publish`` came with participants joining or leaving; without the probe they still
come while the graph starts: BENCHMARKS.md, 18 and 23 Dec 2026).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

__all__ = [
    "ListenersMissing",
    "Requirement",
    "RequirementError",
    "parse_requirements",
    "missing_listeners",
    "names_node",
    "parse_link",
    "missing_links",
]


class RequirementError(ValueError):
    """A requirement that names no node, or a topic the publisher does not have."""


class ListenersMissing(RuntimeError):
    """A node gave up waiting for its listeners and links (``wait_timeout_s``)."""


@dataclass(frozen=True)
class Requirement:
    """``node`` must have a matched subscription on each of ``topics`` (None: every topic)."""

    node: str
    topics: tuple[str, ...] | None = None


def parse_requirements(
    specs: Iterable[str], resolve: Callable[[str], str], published: Iterable[str]
) -> list[Requirement]:
    """Requirements from ``NODE`` / ``NODE:TOPIC,TOPIC`` texts; topics resolved by ``resolve``
    and checked against the ``published`` (resolved) topic names."""
    published = set(published)
    out = []
    for spec in specs:
        node, _, topics_text = spec.strip().partition(":")
        node = node.strip()
        if not node:
            raise RequirementError(f"'{spec}': no node name before ':'")
        if not topics_text.strip():
            out.append(Requirement(node))
            continue
        topics = tuple(resolve(t.strip()) for t in topics_text.split(",") if t.strip())
        unknown = [t for t in topics if t not in published]
        if unknown:
            raise RequirementError(
                f"'{spec}': {', '.join(unknown)} not among the published topics "
                f"({', '.join(sorted(published))})"
            )
        out.append(Requirement(node, topics))
    return out


def names_node(node: str, qualified: str) -> bool:
    """``node`` (plain or fully qualified) names the node whose full name is ``qualified``."""
    return qualified == node if node.startswith("/") else qualified.rsplit("/", 1)[-1] == node


def missing_listeners(
    requirements: Iterable[Requirement],
    subscribers: Mapping[str, Iterable[str]],
    matched: Mapping[str, int],
) -> list[str]:
    """What is still missing, as ``"<node> on <topic>"`` / ``"<n> of <m> matched on <topic>"``.

    ``subscribers``: per published topic, the fully qualified names of the nodes subscribed to
    it (the publisher's own view of the graph); ``matched``: per topic, how many subscriptions
    its publisher serves. A required node seen on the graph but not yet served is still
    missing: the writer must have matched at least as many readers as the required nodes hold
    on the topic (a reader of another node with an incompatible QoS never matches, so it is not
    waited for).
    """
    requirements = list(requirements)
    missing = []
    for topic, names in subscribers.items():
        names = list(names)
        wanted = [r.node for r in requirements if r.topics is None or topic in r.topics]
        held = sum(any(names_node(node, s) for node in wanted) for s in names)
        absent = [node for node in wanted if not any(names_node(node, s) for s in names)]
        missing += [f"{node} on {topic}" for node in absent]
        if not absent and matched.get(topic, 0) < held:
            missing.append(f"{matched.get(topic, 0)} of {held} matched on {topic}")
    return missing


def parse_link(text: str) -> tuple[str, tuple[str, ...]]:
    """``"TOPIC=NODE,NODE"`` -> (TOPIC, (NODE, ...)); :class:`RequirementError` otherwise."""
    topic, sep, nodes = text.partition("=")
    names = tuple(n.strip() for n in nodes.split(",") if n.strip())
    if not sep or not topic.strip() or not names:
        raise RequirementError(f"'{text}' is not TOPIC=NODE[,NODE...]")
    return topic.strip(), names


def missing_links(
    links: Iterable[tuple[str, Iterable[str]]], subscribers: Mapping[str, Iterable[str]]
) -> list[str]:
    """``"<node> subscribed to <topic>"`` for each linked node not among ``subscribers[topic]``
    (the fully qualified names of the nodes subscribed to each linked, resolved topic)."""
    missing = []
    for topic, nodes in links:
        seen = list(subscribers.get(topic, ()))
        missing += [
            f"{node} subscribed to {topic}"
            for node in nodes
            if not any(names_node(node, s) for s in seen)
        ]
    return missing
