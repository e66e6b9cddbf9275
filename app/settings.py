"""Settings of ``vmp-studio serve`` (validated once, at start)."""

from __future__ import annotations

import ipaddress
from pathlib import Path

from pydantic import BaseModel, Field, field_validator, model_validator

from app.store import LocationError, default_path, parse_location

LOOPBACK_NAMES = ("localhost",)


def is_loopback(host: str) -> bool:
    """Whether ``host`` only accepts connections from this machine."""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class Settings(BaseModel):
    """Where the studio listens and what it opens.

    Attributes:
        host: REST host (loopback by default; anything else needs ``token``).
        port: REST port (0: a free port).
        viser_host: Host of the 3D studio (viser has no authentication: loopback by default).
        viser_port: Port of the 3D studio (0: a free port), or None to run without it.
        db: The skill store: an SQLite file, or a ``postgresql://`` URL of a database several
            studio processes may share.
        scene: Scene loaded at start (a name in scenes/humanoid or an MJCF path).
        token: Bearer token every REST call must carry (required off loopback).
        seed_examples: Seed an empty store with the bundled example skills.
        train_examples: Train the seeded hit-ball generalizer (a background job of ~10-30 s).
        realtime: Pace the simulation to the wall clock.
        simulate: Run the live simulation.
        max_body_bytes: Largest JSON request body in bytes (every route; 413 above it).
        max_upload_bytes: Largest request body of another content type in bytes (demonstration
            file uploads; 413 above it).
        db_max_bytes: Largest size of the store's SQLite file in bytes (None: what the disk
            allows); a write beyond it is answered 507, like one on a full disk.
        expose_viser: Allow a 3D-studio host off loopback (it has no authentication).
    """

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    viser_host: str = "127.0.0.1"
    viser_port: int | None = Field(8080, ge=0, le=65535)
    db: str | Path = Field(default_factory=default_path)
    scene: str = "reach"
    token: str | None = None
    seed_examples: bool = True
    train_examples: bool = True
    realtime: bool = True
    simulate: bool = True
    max_body_bytes: int = Field(8 * 1024 * 1024, ge=1)
    max_upload_bytes: int = Field(8 * 1024 * 1024, ge=1)
    db_max_bytes: int | None = Field(None, ge=64 * 1024)
    expose_viser: bool = False

    @field_validator("db")
    @classmethod
    def _known_location(cls, db: str | Path) -> str | Path:
        try:
            parse_location(db)
        except LocationError as error:
            raise ValueError(str(error)) from error
        return db

    @model_validator(mode="after")
    def _off_loopback_needs_consent(self) -> Settings:
        if not is_loopback(self.host) and not self.token:
            raise ValueError(
                f"--host {self.host} is reachable from other machines: give a token with --token-file "
                "PATH (or the environment variable VMP_STUDIO_TOKEN), and every REST call must then "
                "send 'Authorization: Bearer <token>'"
            )
        if self.viser_port is not None and not is_loopback(self.viser_host) and not self.expose_viser:
            raise ValueError(
                f"--viser-host {self.viser_host} is reachable from other machines, and the 3D studio "
                "has no authentication (anyone who reaches it can edit skills): keep it on loopback and "
                "use an SSH tunnel, or pass --expose-viser to accept that"
            )
        return self
