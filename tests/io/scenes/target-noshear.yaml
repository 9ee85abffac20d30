shear: {rate: 0}
run: {target_error: {mu: 0.01}}
