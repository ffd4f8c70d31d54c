"""The view: a fall as a meshcat animation (saved HTML or live on 127.0.0.1). Depends on
:mod:`falldet.robots.model` only."""
