"""The studio's panels, one module each: widgets with their callbacks beside them, and a
``refresh`` that shows the document's state. Domain work happens in :mod:`cadpath.studio.state`."""
