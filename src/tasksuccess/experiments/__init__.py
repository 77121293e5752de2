"""The paper's protocol and the end-to-end jobs built on the public API."""
