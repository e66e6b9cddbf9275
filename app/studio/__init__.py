"""The browser studio: live MuJoCo scene drawn in viser."""
