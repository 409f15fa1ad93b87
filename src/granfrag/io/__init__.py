"""Result files: HDF5, CSV, VTK (ParaView), and the recorder that writes them during a run."""
