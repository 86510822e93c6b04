// Temporary: lets the rl layer configure before its first source lands. Delete when src/rl has real files.
