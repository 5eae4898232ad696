"""The fake UR's own dashboard extension, ``fakeur …`` (a real controller answers "could not understand"): ``state``,
``truth`` and ``stats`` as one JSON line, ``freeze``/``thaw`` the simulator, ``drop [SECONDS]``/``restore`` the
connections, ``protective_stop``, ``unlock``. For tests and for looking at a running stand-in. No I/O of its own.
"""

from __future__ import annotations

import json
from typing import Any


def fakeur_request(ur: Any, request: str) -> str:
    """``fakeur …`` dashboard requests (a stand-in extension; a real controller answers "could not
    understand"): ``state``, ``truth``, ``stats``, ``freeze``, ``thaw``, ``drop [SECONDS]``, ``restore``,
    ``protective_stop``, ``unlock``. Called with the lock held."""
    import json

    words = request.split()
    verb = words[1].lower() if len(words) > 1 else "help"
    if verb == "state":
        snap = ur.sim.snapshot
        mass, cog = ur.sim.configured_payload
        return json.dumps({
            "time": snap.time, "q": snap.q.tolist(), "qd": snap.qd.tolist(),
            "target_q": snap.target_q.tolist(), "target_qd": snap.target_qd.tolist(),
            "tcp_pose": snap.tcp_pose.tolist(), "tcp_speed": snap.tcp_speed.tolist(),
            "tcp_force": snap.tcp_force.tolist(), "ft_raw_wrench": snap.ft_raw_wrench.tolist(),
            "target_tcp_pose": snap.target_tcp_pose.tolist(),
            "true_external_wrench": snap.true_external_wrench.tolist(),
            "protective_stopped": bool(ur.sim.protective_stopped),
            "emergency_stopped": bool(ur.sim.emergency_stopped), "connected": bool(ur.sim.connected),
            "safety_mode": int(ur.sim.safety_mode), "safety_status_bits": int(ur.sim.safety_status_bits),
            "robot_mode": int(ur.sim.robot_mode), "runtime_state": int(ur.script.runtime_state),
            "program_stop_reason": ur.script.stop_reason, "payload_mass": float(mass),
            "payload_cog": [float(x) for x in cog], "frozen": ur.frozen,
        })
    if verb == "truth":
        return json.dumps(ur.sim.ground_truth())
    if verb == "stats":
        st = ur.stats
        comp = sorted(st.tick_compute_s)
        return json.dumps({
            "ticks": st.ticks, "missed_cycles": st.missed_cycles, "skipped_cycles": st.skipped_cycles,
            "max_lateness_s": st.max_lateness_s, "packets_sent": st.packets_sent,
            "connections": st.connections, "dropped": st.dropped, "rtde_clients": ur.rtde_clients(),
            "delayed_packets": st.delayed_packets, "clients": ur.client_info(),
            "tick_compute_p50_s": comp[len(comp) // 2] if comp else 0.0,
            "tick_compute_p99_s": comp[int(len(comp) * 0.99)] if comp else 0.0,
            "commands": {str(k): v for k, v in sorted(ur.script.commands_seen.items())},
        })
    if verb == "freeze":
        ur.frozen = True
        return "frozen"
    if verb == "thaw":
        ur.frozen = False
        return "running"
    if verb == "drop":
        seconds = float(words[2]) if len(words) > 2 else 5.0
        ur.request_drop(seconds)
        return f"dropping every connection and refusing new ones for {seconds:g} s"
    if verb == "restore":
        ur.restore_connections()
        return "accepting connections"
    if verb == "protective_stop":
        ur.sim.trigger_protective_stop("dashboard fakeur protective_stop")
        return "protective stop"
    if verb == "unlock":
        return "unlocked" if ur.sim.unlock_protective_stop() else "still moving"
    return "fakeur commands: state, truth, stats, freeze, thaw, drop [SECONDS], restore, protective_stop, unlock"
