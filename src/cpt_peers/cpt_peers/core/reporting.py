"""Declare, then go home: the end of a mission for a peer that declares the source itself.

Infotaxis and the particle filter estimate the source in their own posterior and declare by their
own rule; after that the mission ends as the paper's does (Li et al. Sec. IV: declare, return home),
so Table I's metrics apply unchanged. This is the same Declare-Source behavior
(``cpt_behaviors.core.declare_source``) the paper's Declare-Source layer drives, configured from the
same scenario keys (``behaviors.declare_source``, ``home``, ``mission``), with the reports the
runner and the nodes route by name: ``declaration`` (once) and ``mission_complete`` (once).
"""

from __future__ import annotations

from cpt_declare.core.layer import DeclareAndReturn, HomeReports

__all__ = ["DeclareAndReturn", "HomeReports"]
