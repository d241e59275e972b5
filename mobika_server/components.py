"""The registry of components, in start order (closed in reverse); a component is on when its section is."""

from __future__ import annotations

from .component import Component
from .slam.service import MappingComponent

COMPONENTS: tuple[type[Component], ...] = (MappingComponent,)
