"""Built-in plugins of layered_locomotion, registered through entry points
exactly as a third-party package would register its own."""
