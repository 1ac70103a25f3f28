protocol: presets
configurations:
  - name: rescue
    preset: elongate-N
steps:
  - set_geometry: {}
