# The paper's JIS 6306 rig with healthy bearings. Keys not given take the project
# defaults, which are the paper's rig (see paper_jis6306.yaml for every value and
# its source). Signature: no defect lines; the varying-compliance line at BPFO
# (147.28 Hz at 300 rad/s) is still there.
/**:
  ros__parameters:
    fault:
      type: none
    sensor:
      noise_stddev: 0.05            # m/s^2 [assumed: a good piezo accelerometer's floor]
