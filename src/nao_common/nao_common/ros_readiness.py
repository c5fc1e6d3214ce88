"""The listeners a publishing node waits for before it starts a stream it cannot repeat.

:class:`ListenerGate` holds a node's publishers and its requirements
(:mod:`nao_common.readiness`); :meth:`ListenerGate.missing` reads the node's own view of the
graph (``get_subscriptions_info_by_topic``: who subscribes) and each publisher's matched count
(``get_subscription_count``: whom the writer serves) and says what is still missing; the
chain's links (``TOPIC=NODE,NODE``) it reads from the same view of the graph.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping

from nao_common.readiness import (
    ListenersMissing,
    missing_links,
    missing_listeners,
    parse_link,
    parse_requirements,
)

__all__ = ["ListenerGate"]


def _qualified(namespace: str, name: str) -> str:
    return f"{namespace.rstrip('/')}/{name}"


def _given(texts: Iterable[str] | None) -> list[str]:
    return [text for text in texts or () if text.strip()]


class ListenerGate:
    """``publishers``: topic (as created) -> rclpy Publisher; ``specs``: requirement texts;
    ``links``: ``TOPIC=NODE,NODE`` texts (topics resolved in the node's namespace);
    ``timeout_s``: how long :meth:`check` waits before it raises (0: no limit). Blank texts
    are left out, so ``['']`` (a command line's way to give an empty string list) means none."""

    def __init__(
        self,
        node,
        publishers: Mapping[str, object],
        specs: Iterable[str],
        links: Iterable[str] = (),
        timeout_s: float = 0.0,
    ):
        self._node = node
        self.timeout_s = float(timeout_s)
        self._since_s = time.monotonic()
        self._publishers = {node.resolve_topic_name(t): p for t, p in publishers.items()}
        self.requirements = parse_requirements(
            _given(specs), node.resolve_topic_name, self._publishers.keys()
        )
        self.links = [
            (node.resolve_topic_name(topic), nodes)
            for topic, nodes in (parse_link(text) for text in _given(links))
        ]

    def _subscribers(self, topic: str) -> list[str]:
        return [
            _qualified(info.node_namespace, info.node_name)
            for info in self._node.get_subscriptions_info_by_topic(topic)
        ]

    def missing(self) -> list[str]:
        """What is still missing (empty: every required listener has matched)."""
        subscribers = {topic: self._subscribers(topic) for topic in self._publishers}
        matched = {t: p.get_subscription_count() for t, p in self._publishers.items()}
        linked = {topic: self._subscribers(topic) for topic, _ in self.links}
        return missing_listeners(self.requirements, subscribers, matched) + missing_links(
            self.links, linked
        )

    def check(self) -> bool:
        """True once nothing is missing; :class:`ListenersMissing`, naming what is, once
        ``timeout_s`` has passed since the gate was made."""
        missing = self.missing()
        if not missing:
            return True
        if self.timeout_s > 0 and time.monotonic() - self._since_s > self.timeout_s:
            raise ListenersMissing(
                f"still missing after {self.timeout_s:g} s: {', '.join(missing)}"
            )
        return False
