"""The field console: a live web view of a field over Zenoh, or of a recording."""
