"""The contact model of a vehicle: ``contact.wheelset.ContactConfig`` from the vehicle parameters.

The vehicle file's wheel profile, flange-back spacing, nominal radius and friction coefficient (Polach mu0)
override the corresponding contact settings; any other contact setting comes from the optional ``[contact]``
table of the vehicle file (fields of ``contact.wheelset.ContactConfig``, checked strictly).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from railcore.strict import ConfigError, from_mapping, to_mapping

__all__ = ["contact_config", "build_contact_model"]


def contact_config(vehicle: Any, extra: Mapping[str, Any] | None = None):
    """ContactConfig for ``vehicle`` (VehicleParams) plus the ``extra`` [contact] table (ConfigError if bad)."""
    from contact.wheelset import ContactConfig

    data = dict(extra or {})
    for key in ("wheel_profile", "flange_back_spacing", "nominal_radius"):
        if key in data:
            raise ConfigError(f"contact.{key} is set by the vehicle ([vehicle.wheelset]); remove it from [contact].")
    ws = vehicle.wheelset
    data.update(wheel_profile=ws.wheel_profile, flange_back_spacing=ws.flange_back_spacing,
                nominal_radius=ws.wheel_radius)
    pol = dict(data.get("polach", {}))
    if "mu0" in pol:
        raise ConfigError("contact.polach.mu0 is set by vehicle.friction; remove it from [contact.polach].")
    pol["mu0"] = vehicle.friction
    data["polach"] = pol
    return from_mapping(ContactConfig, data, "contact")


def build_contact_model(vehicle: Any, extra: Mapping[str, Any] | None = None):
    """``contact.wheelset.WheelsetContactModel`` for the vehicle (profiles loaded once)."""
    from contact.wheelset import WheelsetContactModel

    return WheelsetContactModel.from_config(contact_config(vehicle, extra))


def describe(cfg: Any) -> dict:
    """Plain-dict view of a ContactConfig (for run metadata)."""
    return to_mapping(cfg)
