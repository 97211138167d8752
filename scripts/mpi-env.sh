# Sourced by scripts and tests: lets OpenMPI's mpirun start as root and run more ranks than cores.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
# Containers often lack a usable high-speed fabric; stay on shared memory and TCP loopback quietly.
export OMPI_MCA_btl=self,vader,tcp OMPI_MCA_btl_vader_single_copy_mechanism=none
export OMPI_MCA_pml=ob1
# Start-up (docs/performance.md, "MPI's own start"): mpirun and every rank load all of hwloc's plugins,
# which pull in libxml2 with ICU's 30 MB of data, the X11 and OpenGL libraries and OpenCL's loader to
# describe GPUs and displays Open MPI never uses here; and PMIx sets up shared-memory segments for its
# job data, which a few ranks per node do not need (its hash store passes the same data in messages).
# Together they cut a 1-rank start by ~50 ms of CPU and the ranks' MPI_Init by 0.05-0.15 s.
export HWLOC_PLUGINS_BLACKLIST=hwloc_gl,hwloc_opencl,hwloc_xml_libxml
export PMIX_MCA_gds=hash
