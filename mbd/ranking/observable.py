"""The atoms a model can observe: what its declared observers yield.

An ``<observer>`` yields its ``atom`` attribute when it has one, else
``correct(C)`` for its ``connection`` C, else ``correct_processes(X)`` for its
``component`` X (the rule every observer kind of the ``observers`` package
follows).  A model that declares no observers (a SAM file such as the seed's
Figure 6.4 model, a circuit) can observe every atom of its theory that is
not an assumption (``AB(x)``), an internal link of the compilation (``ok(e)``,
``ok_num_processes(x)``) or a fresh helper atom: the connections' ``correct(e)``,
the processes' ``correct_processes(x)``, the nets and probes of a circuit, the
atoms of its rules.
"""

from __future__ import annotations

from mbd.logic.theory import Theory
from mbd.models.model import Model

__all__ = ["observable_atoms", "observer_atoms", "is_internal"]


def observer_atoms(model: Model) -> list[str]:
    """The atoms the model's observers yield, in declaration order, once each."""
    out: dict[str, None] = {}
    for observer in model.observers:
        attrs = observer.attributes
        atom = (attrs.get("atom") or "").strip()
        connection = (attrs.get("connection") or "").strip()
        component = (attrs.get("component") or "").strip()
        if atom:
            out[atom] = None
        elif connection:
            out[f"correct({connection})"] = None
        elif component:
            out[f"correct_processes({component})"] = None
    return list(out)


def is_internal(name: str) -> bool:
    """An atom no observation names: an assumption, a compilation link, a helper."""
    return (
        name == ""
        or name.startswith(("AB(", "ok(", "ok_num_processes(", "_"))
        or not (name[0].isalnum() or name[0] == "_")
    )


def observable_atoms(model: Model, theory: Theory) -> list[str]:
    """The atoms of ``theory`` that ``model`` can observe (see the module docstring)."""
    if model.observers:
        return [a for a in observer_atoms(model) if a in theory.index and a not in theory.value_ports]
    return [a for a in theory.atoms[1:] if not is_internal(a) and a not in theory.value_ports]
