"""List rows for the sidebar: wires, markers, cables, guides, poses, templates."""

from __future__ import annotations

from typing import Any

import bpy

from . import templates


class _Row:
    """Blender checks ``draw_item``'s arity, so the full signature is spelt out once here."""

    def draw_item(self, _context: Any, layout: Any, _data: Any, item: Any, _icon: int,
                  _active_data: Any, _active_property: str, _index: int = 0,
                  _flt_flag: int = 0) -> None:
        self.draw_row(layout, item)

    def draw_row(self, layout: Any, item: Any) -> None:
        raise NotImplementedError


class BENDIT_UL_rods(_Row, bpy.types.UIList):
    def draw_row(self, layout: Any, item: Any) -> None:
        icon = "BONE_DATA" if item.source == "BONES" else "CURVE_DATA"
        layout.prop(item, "name", text="", emboss=False, icon=icon)
        layout.label(text=item.support.title())


class BENDIT_UL_markers(_Row, bpy.types.UIList):
    def draw_row(self, layout: Any, item: Any) -> None:
        layout.prop(item, "name", text="", emboss=False, icon="EMPTY_AXIS")
        layout.label(text=f"{item.rod} s={item.s:.2f}" + (f" ← {item.bone}" if item.bone else ""))


class BENDIT_UL_cables(_Row, bpy.types.UIList):
    def draw_row(self, layout: Any, item: Any) -> None:
        layout.prop(item, "name", text="", emboss=False, icon="CON_TRACKTO")
        layout.label(text=f"{len(item.guides)} guides, ≤ {item.max_tension:g} N")


class BENDIT_UL_guides(_Row, bpy.types.UIList):
    def draw_row(self, layout: Any, item: Any) -> None:
        layout.label(text=item.rod)
        layout.prop(item, "s", text="s")


class BENDIT_UL_poses(_Row, bpy.types.UIList):
    def draw_row(self, layout: Any, item: Any) -> None:
        layout.prop(item, "name", text="", emboss=False, icon="POSE_HLT")
        error = f"{item.error_max * 1e3:.2f} mm" if item.error_max >= 0 else "–"
        layout.label(text=f"f{item.frame}  err {error}")


def _score(score: float) -> str:
    return f"{score:.3g}" if score >= 0 else "–"  # -1: no similarity score (a generic template)


class BENDIT_UL_templates(_Row, bpy.types.UIList):
    def draw_row(self, layout: Any, item: Any) -> None:
        layout.label(text=item.name, icon="MOD_CURVE")
        others = sum(not templates.is_itself(item, a) for a in item.alternatives)
        layout.label(text=f"{_score(item.score)} (+{others})")


class BENDIT_UL_alternatives(_Row, bpy.types.UIList):
    """A template's alternatives with the parameters that tell one of a type from another; the
    template's own instance, which the core lists among them, is left out."""

    def draw_row(self, layout: Any, item: Any) -> None:
        layout.label(text=f"{item.type}  {templates.params_text(item.params_json)}")
        layout.label(text=_score(item.score))

    def filter_items(self, _context: Any, data: Any, propname: str) -> tuple[list[int], list[int]]:
        shown = self.bitflag_filter_item
        return [0 if templates.is_itself(data, a) else shown for a in getattr(data, propname)], []


CLASSES = (BENDIT_UL_rods, BENDIT_UL_markers, BENDIT_UL_cables, BENDIT_UL_guides,
           BENDIT_UL_poses, BENDIT_UL_templates, BENDIT_UL_alternatives)
