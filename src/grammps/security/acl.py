"""The secure transport of a fleet: TLS files and a Zenoh access-control section.

Pure functions from a scenario's robots and a fleet directory
(:mod:`grammps.security.certs`) to what :class:`~grammps.intercom.zenoh_transport.ZenohParams`
takes: :func:`tls_files` (the authority, a member's certificate and key, checked) and
:func:`access_control` (Zenoh 1.x's ``access_control`` section as plain data).

The access control is applied by every session to what comes *in* over its links
(``ingress``), by the certificate common name of the session on the other end; nothing is
allowed unless a rule says so (``default_permission: deny``). With ``forwarding`` off (peers
linked directly, the ``full`` topology):

* a robot may put only under its own keys, ``grammps/<mission>/from/<robot>/<topic>``, for
  the robot topics (:data:`ROBOT_TOPICS`: pose, map changes, arcs, votes, assignments,
  arrivals and statuses, the mission state, path costs, events, its report); hold only its
  own liveliness token ``alive/<robot>``; and answer history re-requests only for its own
  messages (``history/<robot>/...``);
* an operator may put only ``from/<operator>/<topic>`` for :data:`OPERATOR_TOPICS`;
* an observer (the run's recorder) puts nothing;
* every member may subscribe, watch liveliness and ask the history of this mission.

Assignments, the mission state and votes are the leader's, but any robot may become the
leader: the access control can hold them to the robots' certificates (a robot's own key),
not to the one that leads now; receivers follow only the mission state's leader.

With ``forwarding`` on (Zenoh routers: the ``ring`` topology) a message from a robot comes in
over its neighbour's link, with the neighbour's certificate: the access control can then only
hold puts, tokens and replies to the fleet's robots as a whole (an outsider still cannot join).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, Final

from grammps.intercom.wire import WireError, check_mission_id, check_name, mission_prefix
from grammps.intercom.zenoh_transport import TlsFiles
from grammps.security.certs import (
    CA_CERT,
    ROLES,
    CertError,
    check_issued,
    common_name,
    identity_files,
    init_authority,
    issue,
    load_certificate,
    names,
)

__all__ = [
    "OBSERVER",
    "OPERATOR_TOPICS",
    "ROBOT_TOPICS",
    "access_control",
    "access_control_json",
    "common_name",
    "fleet_roles",
    "prepare_team",
    "secure_transport",
    "tls_files",
]

#: topics a robot publishes (``votes/*``: votes for any robot)
ROBOT_TOPICS: Final = (
    "map",
    "pose",
    "arcs",
    "votes/*",
    "assign",
    "status",
    "state",
    "costs",
    "events",
    "report",
)
#: topics an operator publishes (its requests to the leader: amend the mission, fail a robot)
OPERATOR_TOPICS: Final = ("operator",)
#: the observer certificate a run's recorder uses (``grammps run --distributed --secure``)
OBSERVER: Final = "recorder"

_LISTEN: Final = (
    "declare_subscriber",
    "declare_liveliness_subscriber",
    "liveliness_query",
    "query",
)
_EVERY: Final = (
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
)


def _names(items: Iterable[str], what: str) -> list[str]:
    out: list[str] = []
    for n in items:
        try:
            check_name(n, what)
        except WireError as exc:
            raise CertError(f"access control: {exc.detail}") from None
        if n not in out:
            out.append(n)
    return out


def access_control(
    mission: str,
    robots: Sequence[str],
    *,
    operators: Sequence[str] = (),
    observers: Sequence[str] = (),
    forwarding: bool = False,
    operator_topics: Sequence[str] = OPERATOR_TOPICS,
) -> dict[str, Any]:
    """Zenoh's ``access_control`` section for a mission of ``robots`` (see the module).

    Parameters
    ----------
    mission
        The mission id: every rule is under ``grammps/<mission>/``.
    robots, operators, observers
        The certificate common names of each role. A name in two roles is refused.
    forwarding
        Whether the sessions are Zenoh routers that forward for each other (then a robot's
        rights are the whole fleet's).
    operator_topics
        The topics operators may publish.

    Examples
    --------
    >>> acl = access_control("m", ["R1", "R2"])
    >>> acl["default_permission"], len(acl["subjects"])
    ('deny', 3)
    >>> [r["key_exprs"] for r in acl["rules"] if r["id"] == "put-R1"][0][:2]
    ['grammps/m/from/R1/map', 'grammps/m/from/R1/pose']
    """
    try:
        root = mission_prefix(check_mission_id(mission))
    except WireError as exc:
        raise CertError(f"access control: {exc.detail}") from None
    bots = _names(robots, "robot")
    ops = _names(operators, "operator")
    obs = _names(observers, "observer")
    if not bots:
        raise CertError("access control: a mission needs at least one robot")
    taken: dict[str, str] = {}
    for role, group in (("robot", bots), ("operator", ops), ("observer", obs)):
        for n in group:
            if n in taken:
                raise CertError(
                    f"access control: {n} is both a {taken[n]} and a {role} (a certificate's "
                    f"common name is one identity)"
                )
            taken[n] = role
    members = [*bots, *ops, *obs]
    rules: list[dict[str, Any]] = [
        {
            "id": "send",
            "permission": "allow",
            "flows": ["egress"],
            "messages": list(_EVERY),
            "key_exprs": [f"{root}/**"],
        },
        {
            "id": "listen",
            "permission": "allow",
            "flows": ["ingress"],
            "messages": list(_LISTEN),
            "key_exprs": [f"{root}/**"],
        },
        {
            "id": "answer",
            "permission": "allow",
            "flows": ["ingress"],
            "messages": ["declare_queryable"],
            "key_exprs": [f"{root}/history/**"],
        },
    ]
    subjects: list[dict[str, Any]] = [{"id": "members", "cert_common_names": members}]
    policies: list[dict[str, Any]] = [
        {"id": "members", "rules": ["send", "listen"], "subjects": ["members"]}
    ]

    def own(name: str, topics: Sequence[str]) -> list[str]:
        return [f"{root}/from/{name}/{t}" for t in topics]

    if forwarding:
        rules += [
            {
                "id": "put-fleet",
                "permission": "allow",
                "flows": ["ingress"],
                "messages": ["put"],
                "key_exprs": [f"{root}/from/*/{t}" for t in (*ROBOT_TOPICS, *operator_topics)],
            },
            {
                "id": "token-fleet",
                "permission": "allow",
                "flows": ["ingress"],
                "messages": ["liveliness_token"],
                "key_exprs": [f"{root}/alive/*"],
            },
            {
                "id": "reply-fleet",
                "permission": "allow",
                "flows": ["ingress"],
                "messages": ["reply"],
                "key_exprs": [f"{root}/history/**"],
            },
        ]
        subjects.append({"id": "robots", "cert_common_names": bots})
        policies.append(
            {
                "id": "robots",
                "rules": ["answer", "put-fleet", "token-fleet", "reply-fleet"],
                "subjects": ["robots"],
            }
        )
    else:
        for r in bots:
            rules += [
                {
                    "id": f"put-{r}",
                    "permission": "allow",
                    "flows": ["ingress"],
                    "messages": ["put"],
                    "key_exprs": own(r, ROBOT_TOPICS),
                },
                {
                    "id": f"token-{r}",
                    "permission": "allow",
                    "flows": ["ingress"],
                    "messages": ["liveliness_token"],
                    "key_exprs": [f"{root}/alive/{r}"],
                },
                {
                    "id": f"reply-{r}",
                    "permission": "allow",
                    "flows": ["ingress"],
                    "messages": ["reply"],
                    "key_exprs": [f"{root}/history/{r}/**"],
                },
            ]
            subjects.append({"id": f"robot-{r}", "cert_common_names": [r]})
            policies.append(
                {
                    "id": f"robot-{r}",
                    "rules": ["answer", f"put-{r}", f"token-{r}", f"reply-{r}"],
                    "subjects": [f"robot-{r}"],
                }
            )
    if operator_topics:
        for o in ops:
            rules.append(
                {
                    "id": f"put-{o}",
                    "permission": "allow",
                    "flows": ["ingress"],
                    "messages": ["put"],
                    "key_exprs": own(o, operator_topics),
                }
            )
            subjects.append({"id": f"operator-{o}", "cert_common_names": [o]})
            policies.append(
                {"id": f"operator-{o}", "rules": [f"put-{o}"], "subjects": [f"operator-{o}"]}
            )
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def access_control_json(
    mission: str,
    robots: Sequence[str],
    *,
    operators: Sequence[str] = (),
    observers: Sequence[str] = (),
    forwarding: bool = False,
) -> str:
    """:func:`access_control` as the JSON text :class:`ZenohParams` takes."""
    return json.dumps(
        access_control(
            mission, robots, operators=operators, observers=observers, forwarding=forwarding
        ),
        separators=(",", ":"),
    )


def tls_files(directory: str | Path, name: str, role: str = "robot") -> TlsFiles:
    """The TLS files of ``name`` (a ``robot``, ``operator`` or ``observer``) in the fleet
    directory ``directory``, checked: the authority's certificate exists, the member's
    certificate and key exist, its common name is ``name`` and the authority signed it.

    Raises
    ------
    CertError
        Anything missing or not matching, in one line naming the file.
    """
    d = Path(directory)
    if not d.is_dir():
        raise CertError(f"--secure {d}: no such fleet directory")
    ca_path = d / CA_CERT
    if not ca_path.is_file():
        raise CertError(f"--secure {d}: no {CA_CERT} (the fleet authority's certificate)")
    if role not in ROLES:
        raise CertError(f"role {role!r}: one of {', '.join(ROLES)}")
    cert_path, key_path = identity_files(d, name, role)
    for p in (cert_path, key_path):
        if not p.is_file():
            raise CertError(
                f"--secure {d}: no {p.relative_to(d)} (issue it with `grammps certs {role} "
                f"{name} --dir {d}` where the authority is)"
            )
    check_issued(cert_path, load_certificate(ca_path), name, str(ca_path))
    return TlsFiles(
        ca=str(ca_path.resolve()), certificate=str(cert_path.resolve()), key=str(key_path.resolve())
    )


def prepare_team(
    directory: str | Path, robots: Sequence[str], observer: str = OBSERVER
) -> list[str]:
    """Make sure the fleet directory ``directory`` holds a certificate for every robot and
    for the recorder (``observer``); return what was issued here.

    A missing or empty directory gets a new authority. Certificates already there are kept
    (and checked by :func:`tls_files` when used); missing ones are issued when the
    authority's key is there, else :class:`CertError` names the first one missing.
    """
    d = Path(directory)
    if d.exists() and not d.is_dir():
        raise CertError(f"--secure {d}: not a directory")
    issued: list[str] = []
    if not d.exists() or not any(d.iterdir()):
        init_authority(d)
        issued.append("authority")
    for name, role in [*((r, "robot") for r in robots), (observer, "observer")]:
        if not identity_files(d, name, role)[0].exists():
            issue(d, name, role)
            issued.append(f"{role} {name}")
    return issued


def fleet_roles(directory: str | Path) -> tuple[list[str], list[str]]:
    """The operators and observers whose certificates (public ``.pem``) are in
    ``directory``: the members a node lets in beside the scenario's robots."""
    return names(directory, "operator"), names(directory, "observer")


def secure_transport(
    directory: str | Path,
    name: str,
    role: str,
    mission: str,
    robots: Sequence[str],
    *,
    forwarding: bool = False,
    lease_ms: int = 2000,
) -> dict[str, Any]:
    """What :class:`~grammps.intercom.zenoh_transport.ZenohParams` takes for member ``name``
    (a ``robot``, ``operator`` or ``observer``) of a secure fleet: ``tls`` (its TLS files,
    checked), ``access_control`` (this mission's, for the fleet directory's operators and
    observers) and ``auth`` (its signing key and every member's certificate,
    :func:`~grammps.security.signing.fleet_authenticity`); with ``forwarding`` (routers: the
    access control cannot hold a token to its robot) also ``presence``: a token counts only
    with signed messages behind it, within three leases (at least 5 s).

    Raises
    ------
    CertError
        A file missing or not the fleet's (one line naming it).
    """
    from grammps.security.signing import fleet_authenticity

    tls = tls_files(directory, name, role)
    operators, observers = fleet_roles(directory)
    if role == "operator" and name not in operators:
        operators.append(name)
    acl = access_control_json(
        mission, list(robots), operators=operators, observers=observers, forwarding=forwarding
    )
    auth = fleet_authenticity(directory, name, role, robots)
    out: dict[str, Any] = {"tls": tls, "access_control": acl, "auth": auth}
    if forwarding:
        out["presence"] = max(5.0, 3 * lease_ms / 1000)
    return out
