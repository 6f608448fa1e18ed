"""The studio's document and derived results, with no viser import (tested without a browser)."""

from .colors import COLOR_MODES, colors_for
from .studio_state import MODE_LABELS, MODES, Pick, StudioError, StudioState

__all__ = ["COLOR_MODES", "MODES", "MODE_LABELS", "Pick", "StudioError", "StudioState", "colors_for"]
