// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco job type "softshadow-bake": soft-shadow bakes of a .blend on a render farm
// (docs/farm.md). Install: copy this file into the `scripts/` folder beside the Manager's
// executable (flamenco-manager) and reload the job types; no restart is needed.
//
// Each chunk of frames is one task running, through the Worker's `exec` command,
//     {softshadow} [exe_args] bake BLEND -o OUTPUT --frames A-B [--resume] [options]
// where {softshadow} is a Manager variable: the project's launcher (./softshadow), or Blender
// itself with exe_args "-c softshadow" when the extension is installed. Any number of chunks
// may bake into one output folder at once: each frame is claimed by one process, and bake.json
// lists every finished frame. A last task, depending on every chunk, runs
//     {softshadow} [exe_args] check-manifest OUTPUT --frames FRAMES
// which fails unless every frame is done with complete files, and writes OUTPUT/bake_summary.json.
// Bad settings throw here, so the submission itself fails with Flamenco's error.

const MODELS = ["paper", "exact_tangent", "smooth", "physical", "reference"];
const ENGINES = ["cycles", "eevee"];
const MAX_AA = 4;

const JOB_TYPE = {
    label: "Soft Shadows Bake",
    description: "Bake soft shadows of implicit primitives (softshadow), chunk by chunk, into one folder",
    settings: [
        { key: "blendfile", type: "string", subtype: "file_path", required: true,
          description: "The .blend file to bake (on shared storage, as the Workers see it)" },
        { key: "output", type: "string", subtype: "dir_path", required: true,
          description: "Output folder (shared storage); OUTPUT/bake.json lists what was made" },
        { key: "frames", type: "string", required: true,
          eval: "f'{C.scene.frame_start}-{C.scene.frame_end}'",
          description: "Frames to bake: '47', '1-250', '1-30, 40-50'" },
        { key: "chunk_size", type: "int32", default: 10, propargs: {min: 1},
          description: "Frames per task" },
        { key: "model", type: "string", default: "", choices: [""].concat(MODELS),
          description: "Penumbra model (empty: the scene's)" },
        { key: "engine", type: "string", default: "", choices: [""].concat(ENGINES),
          description: "Render engine of the passes (empty: the scene's)" },
        { key: "aa", type: "int32", default: 0, propargs: {min: 0, max: MAX_AA},
          description: "K x K sub-pixel evaluation, 1.." + MAX_AA + " (0: the scene's)" },
        { key: "resume", type: "bool", default: true,
          description: "Skip frames already done in the folder with complete files (also when a task is requeued)" },
        { key: "scene", type: "string", default: "", visible: "submission",
          description: "Scene to bake (empty: the file's active scene)" },
        { key: "extra_args", type: "string", default: "", visible: "submission",
          description: "More bake options, e.g. '--resolution 1920x1080 --samples 16'" },
        { key: "exe_args", type: "string", default: "", visible: "submission",
          description: "Arguments before the subcommand: '-c softshadow' when {softshadow} is Blender" },
    ]
};

function fail(key, message) {
    throw `softshadow-bake: setting "${key}": ${message}`;
}

function checkSettings(s) {
    if (typeof s.blendfile !== "string" || s.blendfile.trim() === "") {
        fail("blendfile", "missing: the .blend file to bake");
    }
    if (!s.blendfile.toLowerCase().endsWith(".blend")) {
        fail("blendfile", `${s.blendfile} is not a .blend file`);
    }
    if (typeof s.output !== "string" || s.output.trim() === "") {
        fail("output", "missing: the output folder");
    }
    if (s.output.indexOf("#") >= 0) {
        fail("output", `${s.output} must not contain '#'`);
    }
    if (typeof s.frames !== "string" || s.frames.trim() === "") {
        fail("frames", "empty frame range");
    }
    const chunk = s.chunk_size === undefined ? 10 : s.chunk_size;
    if (!Number.isInteger(chunk) || chunk < 1) {
        fail("chunk_size", `must be a whole number of at least 1, got ${chunk}`);
    }
    if (s.model && MODELS.indexOf(s.model) < 0) {
        fail("model", `unknown model "${s.model}" (one of ${MODELS.join(", ")})`);
    }
    if (s.engine && ENGINES.indexOf(s.engine) < 0) {
        fail("engine", `unknown engine "${s.engine}" (one of ${ENGINES.join(", ")})`);
    }
    if (s.aa !== undefined && (!Number.isInteger(s.aa) || s.aa < 0 || s.aa > MAX_AA)) {
        fail("aa", `must be 0 (the scene's) or 1..${MAX_AA}, got ${s.aa}`);
    }
    let chunks;
    try {
        chunks = frameChunker(s.frames, chunk);
    } catch (err) {
        fail("frames", `${s.frames}: ${err}`);
    }
    if (!chunks || chunks.length === 0) {
        fail("frames", `${s.frames}: empty frame range`);
    }
    return chunks;
}

function bakeArgs(s, frames, resume) {
    let args = ["bake", s.blendfile, "-o", s.output, `--frames=${frames}`];
    if (resume) args.push("--resume");
    if (s.model) args.push("--model", s.model);
    if (s.engine) args.push("--engine", s.engine);
    if (s.aa) args.push("--aa", `${s.aa}`);
    if (s.scene) args.push("--scene", s.scene);
    return args.concat(s.extra_args ? shellSplit(s.extra_args) : []);
}

// The runs of consecutive frames of a chunk ("1,2" -> ["1-2"], "3-5,7" -> ["3-5", "7"]).
function frameRuns(chunk) {
    const frames = [];
    for (const part of chunk.split(",")) {
        const ends = part.trim().split(/(?<=\d)-/).map(Number);
        for (let f = ends[0]; f <= ends[ends.length - 1]; f++) frames.push(f);
    }
    const runs = [];
    let start = frames[0];
    for (let i = 1; i <= frames.length; i++) {
        if (i === frames.length || frames[i] !== frames[i - 1] + 1) {
            const end = frames[i - 1];
            runs.push(start === end ? `${start}` : `${start}-${end}`);
            start = frames[i];
        }
    }
    return runs;
}

function compileJob(job) {
    const s = job.settings;
    const chunks = checkSettings(s);
    const before = s.exe_args ? shellSplit(s.exe_args) : [];

    // resume on: every chunk bakes with --resume (frames done before the job, or before a
    // requeue, are skipped). Resume off: the first chunk bakes without --resume, which starts
    // the folder afresh (earlier bakes' records dropped), and every other chunk waits for it
    // and bakes with --resume, so that it skips only frames this job finished.
    const resumeAll = s.resume !== false;
    const bakeTasks = [];
    for (const chunk of chunks) {
        const task = author.Task(`bake-${chunk}`, "blender");
        const resume = resumeAll || bakeTasks.length > 0;
        // one bake per run of consecutive frames ("1,2" is one run, "3,5" two)
        frameRuns(chunk).forEach((run, i) => {
            task.addCommand(author.Command("exec", {
                exe: "{softshadow}",
                args: before.concat(bakeArgs(s, run, resume || i > 0)),
            }, frameCount(run)));
        });
        if (!resumeAll && bakeTasks.length > 0) {
            task.addDependency(bakeTasks[0]);
        }
        job.addTask(task);
        bakeTasks.push(task);
    }

    const check = author.Task("check-manifest", "misc");
    check.addCommand(author.Command("exec", {
        exe: "{softshadow}",
        args: before.concat(["check-manifest", s.output, `--frames=${s.frames.replace(/\s+/g, "")}`]),
    }));
    for (const task of bakeTasks) {
        check.addDependency(task);
    }
    job.addTask(check);
}
