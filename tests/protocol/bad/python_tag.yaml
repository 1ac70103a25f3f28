protocol: !!python/object/apply:os.system ["echo pwned"]
configurations:
  - name: baseline
steps:
  - set_geometry: {}
