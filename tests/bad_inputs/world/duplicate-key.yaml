floor: {size_m: [10, 8], friction: 0.8}
start: {pose: [1, 1, 0]}
floor: {size_m: [12, 8], friction: 0.8}
