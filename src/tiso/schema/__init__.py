"""The JSON Schema of tiso robot files (shipped as package data)."""
