"""Every built-in plugin (the ``shrecbench`` distribution) passes the conformance kit, as a third
party's would (``docs/writing-plugins.md``, "Checking your plugin")."""

from shrecbench.testing import parametrize_plugin_checks


@parametrize_plugin_checks(distribution="shrecbench")
def test_conformance(check):
    check()
