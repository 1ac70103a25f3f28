protocol: types
configurations:
  - name: baseline
steps:
  - set_geometry: {}
  - repeat:
      times: five
      steps:
        - wait: {duration: 1 s}
