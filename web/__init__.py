"""The dashboard's pages (``*.html``) and ``static/`` files, installed as the package data
``ripplelab.server.web`` and served by :mod:`ripplelab.server.webapp`. No Python here."""
