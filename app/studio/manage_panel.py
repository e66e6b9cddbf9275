"""The "Manage skills" folder: create a skill, rename, duplicate or delete the selected one, and
reset the bundled examples.

"New skill" takes a name, the kind (a task-space pose skill or an n-D position skill), its
dimensions (3 for a task-space skill), the elementary trajectory, the kernels per dimension and
the duration before fitting. Deleting a skill and resetting the examples ask for confirmation in
a modal window of the browser that asked. Every action is a :class:`~app.studio.front.FrontEnd`
method run on its worker.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import viser

from app.seed import EXAMPLE_SKILLS
from app.skills import ELEMENTARY, KINDS, SkillConfig

if TYPE_CHECKING:
    from app.studio.front import FrontEnd

_DEFAULTS = SkillConfig()


class ManagePanel:
    """The GUI of creating, renaming, duplicating and deleting skills."""

    def __init__(self, front: FrontEnd) -> None:
        self.front, gui = front, front.server.gui
        with gui.add_folder("Manage skills", order=5, expand_by_default=False):
            gui.add_markdown("**New skill**")
            self.name = gui.add_text("Skill name", "new skill")
            self.kind = gui.add_dropdown("Kind", KINDS, initial_value=_DEFAULTS.kind)
            self.n_dims = gui.add_number(
                "Dimensions", _DEFAULTS.n_dims, min=1, max=32, step=1, disabled=True, hint="3 for taskspace"
            )
            self.elementary = gui.add_dropdown("Elementary", ELEMENTARY, initial_value=_DEFAULTS.elementary)
            self.n_kernels = gui.add_number("Kernels", _DEFAULTS.n_kernels, min=2, max=200, step=1)
            self.duration = gui.add_number("Duration (s)", _DEFAULTS.duration, min=0.1, max=60.0, step=0.1)
            self.create = gui.add_button("Create skill", icon=viser.Icon.PLUS, color="green")
            gui.add_markdown("**Selected skill**")
            self.new_name = gui.add_text("New name", "", hint="For Rename and Duplicate")
            self.rename = gui.add_button("Rename", disabled=True)
            self.duplicate = gui.add_button("Duplicate", icon=viser.Icon.COPY, disabled=True)
            self.delete = gui.add_button("Delete skill", icon=viser.Icon.TRASH, color="red", disabled=True)
            self.reset = gui.add_button(
                "Reset examples", icon=viser.Icon.REFRESH, hint=f"Re-seed {', '.join(EXAMPLE_SKILLS)}"
            )
        self.kind.on_update(front.quiet.wrap(self._on_kind))
        self.create.on_click(front.callback(self._create))
        self.rename.on_click(front.callback(lambda: front.rename_skill(self.new_name.value)))
        self.duplicate.on_click(front.callback(lambda: front.duplicate_skill(self.new_name.value)))
        self.delete.on_click(self._confirm_delete)
        self.reset.on_click(self._confirm_reset)
        self._skill_name = ""

    def set_selected(self, name: str | None) -> None:
        """Enable the buttons of the selected skill called ``name`` (None: no skill)."""
        self._skill_name = name or ""
        for button in (self.rename, self.duplicate, self.delete):
            button.disabled = name is None

    def _on_kind(self, _event: Any) -> None:
        taskspace = self.kind.value == "taskspace"
        if taskspace:
            self.front.quiet.assign(self.n_dims, 3)
        self.n_dims.disabled = taskspace

    def _create(self) -> None:
        config = {
            "kind": self.kind.value,
            "n_dims": int(self.n_dims.value),
            "elementary": self.elementary.value,
            "n_kernels": int(self.n_kernels.value),
            "duration": float(self.duration.value),
        }
        self.front.create_skill(self.name.value, config)

    def _confirm_delete(self, event: viser.GuiEvent[viser.GuiButtonHandle]) -> None:
        skill_id = self.front.skill_id
        if skill_id is None or event.client is None:
            return
        self._confirm(
            event.client,
            "Delete skill",
            f"Delete **{self._skill_name}** with its demonstrations, via-points and generalizers?",
            "Delete",
            lambda: self.front.delete_skill(skill_id),
        )

    def _confirm_reset(self, event: viser.GuiEvent[viser.GuiButtonHandle]) -> None:
        if event.client is None:
            return
        self._confirm(
            event.client,
            "Reset examples",
            f"Replace the example skills ({', '.join(EXAMPLE_SKILLS)}) with fresh ones? Other skills stay.",
            "Reset",
            self.front.reset_examples,
        )

    def _confirm(
        self, client: viser.ClientHandle, title: str, text: str, label: str, action: Callable[[], object]
    ) -> None:
        """A modal in ``client``'s browser: ``label`` runs ``action`` on the worker, "Cancel" closes it."""
        front = self.front
        with client.gui.add_modal(title) as modal:
            client.gui.add_markdown(text)
            confirm = client.gui.add_button(label, color="red")
            cancel = client.gui.add_button("Cancel")

        def run(_event: Any) -> None:
            modal.close()
            front.worker.submit(front.notifier.guard, action)

        confirm.on_click(run)
        cancel.on_click(lambda _event: modal.close())
