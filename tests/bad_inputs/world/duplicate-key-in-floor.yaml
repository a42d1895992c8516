floor: {size_m: [10, 8], friction: 0.8, friction: 0.2}
start: {pose: [1, 1, 0]}
