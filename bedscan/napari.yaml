name: bedscan
display_name: bedscan
contributions:
  commands:
    - id: bedscan.get_reader
      python_name: bedscan._napari:get_reader
      title: Open a bedscan bed file
  readers:
    - command: bedscan.get_reader
      filename_patterns: ["*.tif", "*.tiff"]
      accepts_directories: false
