"""The studio as a web app: launch, the origin and token guard, the checks on every value and upload, the
one job queue all tabs share, and the escaping of user text."""
