"""Kiosk mode: capture agents report by heartbeat and receive the operator's start/stop commands.

An agent calls ``POST /agents/heartbeat`` every second or two with its token (one agent per
token); the answer carries its pending commands. A command not reported back within
``REDELIVER_S`` is delivered again, so an agent that crashed gets it after restarting (command
ids make that idempotent on the agent's side).
"""

from __future__ import annotations

import json
from datetime import timedelta
from typing import Annotated, Any

from fastapi import APIRouter, Depends
from sqlalchemy import or_, select

from kinegraph.api.deps import ApiError, DbDep, get_or_404
from kinegraph.api.auth import Editor, Reader, Uploader
from kinegraph.api.captures import may_use
from kinegraph.db.models import Agent, AgentCommand, Capture, aware, utcnow
from kinegraph.api.schemas import (AgentHeartbeat, AgentPublic, CommandCreate, CommandPublic, CommandResult,
                                  HeartbeatAnswer)

router = APIRouter(prefix="/agents", tags=["agents"])

#: an agent is online when its last heartbeat is at most this old, seconds
ONLINE_S = 15.0
#: a delivered command not reported back for this long is delivered again, seconds
REDELIVER_S = 30.0


def get_agent(agent_id: str, db: DbDep) -> Agent:
    return get_or_404(db, Agent, agent_id, "agent")


AgentDep = Annotated[Agent, Depends(get_agent)]


def public(a: Agent) -> AgentPublic:
    online = utcnow() - aware(a.last_seen_at) <= timedelta(seconds=ONLINE_S)
    return AgentPublic.model_validate(a).model_copy(update={"online": online})


@router.post("/heartbeat", response_model=HeartbeatAnswer)
def heartbeat(user: Uploader, body: AgentHeartbeat, db: DbDep) -> HeartbeatAnswer:
    """Report the agent's state; answers its pending commands (and marks them delivered)."""
    if len(json.dumps(body.info)) > 8192:
        raise ApiError(422, code="agent.info_too_large")
    agent = db.scalar(select(Agent).where(Agent.token_id == user.token_id))
    now = utcnow()
    if agent is None:
        agent = Agent(token_id=user.token_id, name=body.name)
        db.add(agent)
    agent.name, agent.state, agent.info, agent.last_seen_at = body.name, body.state, body.info, now
    db.flush()
    due = or_(AgentCommand.status == "pending",
              (AgentCommand.status == "delivered") & (AgentCommand.delivered_at < now - timedelta(seconds=REDELIVER_S)))
    cmds = list(db.scalars(select(AgentCommand).where(AgentCommand.agent_id == agent.id, due)
                           .order_by(AgentCommand.created_at)))
    for c in cmds:
        c.status, c.delivered_at = "delivered", now
    db.commit()
    return HeartbeatAnswer(agent_id=agent.id, commands=[CommandPublic.model_validate(c) for c in cmds])


@router.get("", response_model=list[AgentPublic])
def list_agents(_: Reader, db: DbDep) -> list[AgentPublic]:
    """Known agents with their last state and whether they are online."""
    return [public(a) for a in db.scalars(select(Agent).order_by(Agent.name))]


@router.post("/{agent_id}/commands", response_model=CommandPublic, status_code=201)
def command(_: Editor, agent: AgentDep, body: CommandCreate, db: DbDep) -> Any:
    """Ask an agent to start a take (with its name) or stop the current one."""
    if body.action == "start" and not body.name:
        raise ApiError(422, code="agent.start_needs_name")
    c = AgentCommand(agent_id=agent.id, action=body.action, args={"name": body.name} if body.name else {})
    db.add(c)
    db.commit()
    return c


@router.get("/{agent_id}/commands", response_model=list[CommandPublic])
def commands(_: Reader, agent: AgentDep, db: DbDep) -> list[AgentCommand]:
    """The agent's 50 newest commands and their outcomes."""
    return list(db.scalars(select(AgentCommand).where(AgentCommand.agent_id == agent.id)
                           .order_by(AgentCommand.created_at.desc()).limit(50)))


@router.post("/commands/{command_id}/result", response_model=CommandPublic)
def result(user: Uploader, command_id: str, body: CommandResult, db: DbDep) -> Any:
    """The agent reports how a command ended (``capture_id`` of a started take)."""
    c = db.get(AgentCommand, command_id)
    agent = db.get(Agent, c.agent_id) if c else None
    if c is None or agent is None or agent.token_id != user.token_id:
        raise ApiError(404, code="agent.no_command", params={"id": command_id})
    if body.capture_id is not None:  # a take this agent opened, never another agent's
        cap = db.get(Capture, body.capture_id)
        if cap is None or not may_use(user, cap):
            raise ApiError(422, code="agent.not_its_capture", params={"id": body.capture_id})
    if c.status not in ("done", "failed"):
        c.status, c.finished_at = body.status, utcnow()
        c.result = body.model_dump(exclude={"status"}, exclude_none=True)
        db.commit()
    return c
