name: "bad/name"
