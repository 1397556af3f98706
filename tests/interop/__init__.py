"""Third-party runners (libcosim, ecos) for the exported system: no project imports."""
