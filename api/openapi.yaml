openapi: 3.1.0
info:
  title: granular-texture
  version: 0.1.0
  summary: Tilt experiments of Staron & Radjai (2005) as a service.
  description: |
    A queue of 2D contact-dynamics tilt experiments and their texture analysis (SPEC
    sections 3 and 4). Runs are queued by `POST /runs`, run by the server's workers, and
    their results served once they have succeeded. A run tilts the bed its parameters prepare
    (`preparation`), or a bed uploaded by `POST /beds` (its parameter `bed`).

    Errors are RFC 9457 problem details (`application/problem+json`), always with an
    `errors` array (field errors of a validation problem, else empty). Unknown body fields
    and unknown query parameters are errors. Request bodies are at most 64 KiB (8 MiB for
    `POST /beds`) and must carry a Content-Length (chunked bodies are refused with 411).

    A study (`POST /studies`) is a set of runs varied along axes, with the aggregates of their
    texture documents (`GET /studies/{id}/summary`).

    When the server runs with `--token`, `POST /runs`, `POST /runs/{id}/cancel`,
    `DELETE /runs/{id}`, `POST /beds` and the POST and DELETE of studies need `Authorization: Bearer <token>` (401 otherwise);
    reads need none, unless the server also runs with `--reads token`: then every GET under
    /runs, /studies and /beds needs it too (`/healthz`, `/params` and the page stay open).

    JSON, CSV and text answers of 1 KiB or more are compressed with brotli or gzip when the
    request's `Accept-Encoding` accepts one (brotli first); they say `Vary: Accept-Encoding`,
    and a compressed answer's ETag is the identity's with the coding appended inside the
    quotes (`"abc"` becomes `"abc-gzip"`). `If-None-Match` takes either.

    Units: lengths in the mean grain diameter D, time in sqrt(D/g), energies in m g D, angles
    in degrees. Times are RFC 3339 in UTC with milliseconds.
servers:
  - url: http://127.0.0.1:8080
paths:
  /healthz:
    get:
      summary: Liveness, and the counts of runs by status.
      responses:
        "200":
          description: The server is up.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
        "503":
          description: The database does not answer.
  /metrics:
    get:
      summary: The service's metrics, in Prometheus's text exposition format.
      description: |
        Counters and histograms since the server started: `granular_http_requests_total`
        and `granular_http_request_duration_seconds` (by route, as its path here, method
        and status), `granular_runs_finished_total` (by status),
        `granular_run_phase_seconds` (the wall time of succeeded runs by phase: bed, relax,
        tilt, avalanche, analysis, write, total), `granular_reclaimed_bytes_total` (run files
        deleted). Gauges read at the scrape: `granular_runs` (by status),
        `granular_queue_depth`, `granular_workers`, `granular_workers_busy`,
        `granular_run_step` and `granular_run_steps_per_second` (per running run),
        `granular_disk_bytes` (by kind: run_files, checkpoints, beds, database).
        Needs the token whenever the server has one.
      security: [{bearer: []}, {}]
      responses:
        "200":
          description: The exposition (text format 0.0.4).
          content:
            text/plain:
              schema: {type: string}
        "401":
          description: The server has a token and the request does not carry it.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
  /params:
    get:
      summary: The default run parameters and their JSON Schema (for forms).
      responses:
        "200":
          description: "{defaults, schema}"
          content:
            application/json:
              schema:
                type: object
                properties:
                  defaults: {$ref: "#/components/schemas/RunParams"}
                  schema: {type: object, description: JSON Schema draft 2020-12 of RunParams.}
  /runs:
    post:
      summary: Queue a run.
      security: [{bearer: []}, {}]
      parameters:
        - {$ref: "#/components/parameters/IdempotencyKey"}
      requestBody:
        description: Every field optional; missing or null fields take the paper's values. An
          empty body takes every default.
        content:
          application/json:
            schema: {$ref: "#/components/schemas/RunParams"}
            examples:
              quick_start: {value: {grains: 400, width: 20}}
              paper: {value: {}}
              friction_study: {value: {name: "mu 0.3", friction: 0.3, seed: 2}}
      responses:
        "202":
          description: Queued.
          headers:
            Location: {schema: {type: string, example: /runs/3f2a9c0d1b7e4a55}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Run"}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "411": {$ref: "#/components/responses/Problem"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/ValidationProblem"}
        "429":
          description: The queue already holds --queue-limit queued runs.
          headers:
            Retry-After: {schema: {type: integer}, description: Seconds.}
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
    get:
      summary: List runs, newest first.
      parameters:
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 100, default: 20}}
        - name: page_token
          in: query
          description: The next_page_token of the previous page (opaque).
          schema: {type: string}
        - name: status
          in: query
          description: One status or a comma-separated list of them.
          schema: {type: string, example: "queued,running"}
        - name: study
          in: query
          description: Only the runs of this study (404 when there is no such study).
          schema: {type: string, example: 5b1c0e9f2a7d4c33}
      responses:
        "200":
          description: One page.
          content:
            application/json:
              schema:
                type: object
                required: [runs, next_page_token]
                properties:
                  runs: {type: array, items: {$ref: "#/components/schemas/Run"}}
                  next_page_token: {type: [string, "null"]}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "422": {$ref: "#/components/responses/ValidationProblem"}
  /runs/{id}:
    parameters:
      - {$ref: "#/components/parameters/RunId"}
    get:
      summary: One run.
      responses:
        "200":
          description: The run.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Run"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
    delete:
      summary: Remove a finished run (succeeded, failed or cancelled) and its files.
      security: [{bearer: []}, {}]
      responses:
        "204": {description: Removed.}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409":
          description: The run is queued or running (cancel it first).
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
  /runs/{id}/texture:
    parameters:
      - {$ref: "#/components/parameters/RunId"}
    get:
      summary: The texture document of SPEC section 3 (the same as `granular run --texture`).
      parameters:
        - {name: If-None-Match, in: header, schema: {type: string}}
        - {$ref: "#/components/parameters/Format"}
      responses:
        "200":
          description: The document; ETag is strong and stable for the run (JSON only). As CSV,
            its per-xi arrays, one row per xi (xi, p_xi, mean_force, fabric_lambda1,
            fabric_lambda2, fabric_anisotropy, fabric_direction; an undefined value is an
            empty field).
          headers:
            ETag: {schema: {type: string}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Texture"}
            text/csv:
              schema: {type: string}
        "304": {description: Not modified (If-None-Match matched the ETag).}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/NotSucceeded"}
        "422": {$ref: "#/components/responses/ValidationProblem"}
  /runs/{id}/series:
    parameters:
      - {$ref: "#/components/parameters/RunId"}
    get:
      summary: The per-step series of Fig. 1, as column arrays.
      parameters:
        - name: every
          in: query
          description: Keep points 0, every, 2 every, ... and the last one.
          schema: {type: integer, minimum: 1, maximum: 1000000, default: 1}
        - {$ref: "#/components/parameters/Format"}
      responses:
        "200":
          description: The series; as CSV, one row per kept point (step, theta, mean_eta,
            kinetic_energy, contacts, iterations, residual, converged as 1 or 0, penetration).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Series"}
            text/csv:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/NotSucceeded"}
        "422": {$ref: "#/components/responses/ValidationProblem"}
  /runs/{id}/avalanches:
    parameters:
      - {$ref: "#/components/parameters/RunId"}
    get:
      summary: The avalanches of a run with cycles, each to its arrest (docs/avalanches.md).
      parameters:
        - {$ref: "#/components/parameters/Format"}
      responses:
        "200":
          description: The avalanches, with their velocity profiles; as CSV, one row per
            avalanche of its single numbers (index, theta_start, theta_stop, hysteresis,
            start_step, stop_step, duration, peak_energy, theta_peak, peak_time,
            energy_released, mobilised, flowing_depth, height_before, height_after, rest_theta,
            arrested as 1 or 0, aftershocks). A run without cycles has none.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Avalanches"}
            text/csv:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/NotSucceeded"}
        "422": {$ref: "#/components/responses/ValidationProblem"}
  /runs/{id}/network:
    parameters:
      - {$ref: "#/components/parameters/RunId"}
    get:
      summary: A contact network snapshot (Fig. 6), of the window or of the survey.
      parameters:
        - name: theta
          in: query
          description: Degrees; the snapshot nearest to it, of the window or the survey.
            Default the middle snapshot of the window.
          schema: {type: number}
        - name: xi
          in: query
          description: The critical contacts whose clusters label the contacts (eta >= 1 - xi).
            Default the run's critical_xi.
          schema: {type: number, minimum: 0, maximum: 1}
      responses:
        "200":
          description: The snapshot.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Network"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/NotSucceeded"}
        "422": {$ref: "#/components/responses/ValidationProblem"}
  /runs/{id}/clusters:
    parameters:
      - {$ref: "#/components/parameters/RunId"}
    get:
      summary: The critical contacts and their clusters against theta, the power law of the
        susceptibility and the precursor bursts (docs/clusters.md).
      parameters:
        - name: xi
          in: query
          description: Critical contacts are those with eta >= 1 - xi. Default the run's
            critical_xi, whose document the run stored; another value is analysed again from
            the run file.
          schema: {type: number, minimum: 0, maximum: 1}
        - name: theta
          in: query
          description: Comma-separated slopes (at most 100); only the size distributions of
            the snapshots nearest them are given. Default every snapshot's.
          schema: {type: string}
      responses:
        "200":
          description: The document.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Clusters"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/NotSucceeded"}
        "422": {$ref: "#/components/responses/ValidationProblem"}
  /runs/{id}/data.h5:
    parameters:
      - {$ref: "#/components/parameters/RunId"}
    get:
      summary: The run's HDF5 file (SPEC section 5).
      responses:
        "200":
          description: The file.
          content:
            application/x-hdf5:
              schema: {type: string, contentMediaType: application/x-hdf5}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/NotSucceeded"}
  /runs/{id}/data.xmf:
    parameters:
      - {$ref: "#/components/parameters/RunId"}
    get:
      summary: The XDMF description of the run's HDF5 file, for ParaView (docs/paraview.md).
      description: Two temporal collections over every snapshot (the survey's and the
        window's), theta in degrees as the time. "grains" are points with radius, fixed,
        velocity and angular_velocity; "contacts" are lines between the two grains' centres
        with force (f_N, f_T), eta, F_over_F_h and crosses_seam (1 for a contact across the
        periodic seam, whose line spans the bed). It names the HDF5 file as data.h5's download
        is named (<id>.h5), so that the two saved in one folder open together.
      responses:
        "200":
          description: The XML.
          content:
            application/xml:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409": {$ref: "#/components/responses/NotSucceeded"}
  /runs/{id}/cancel:
    parameters:
      - {$ref: "#/components/parameters/RunId"}
    post:
      summary: Cancel a queued or running run.
      security: [{bearer: []}, {}]
      responses:
        "200":
          description: Cancelled; a running experiment stops at its next step.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Run"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409":
          description: The run is already finished.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
  /studies:
    post:
      summary: Create a study (a base parameter set and the axes it varies) and queue its runs.
      description: The runs are the product of the points and the axes, expanded points
        first, then the axes in name order with seed last; each is validated like a POST /runs
        body and named "<name> <field>=<value> ...". At most 200 runs; all of them enter the
        queue at once, in order, while it has room (fewer than --queue-limit queued runs), even
        past the limit; a full queue refuses the study (429). They are
        ordinary runs (GET /runs/{id}) that share cached beds, and are deleted with their
        study only.
      security: [{bearer: []}, {}]
      parameters:
        - {$ref: "#/components/parameters/IdempotencyKey"}
      requestBody:
        content:
          application/json:
            schema: {$ref: "#/components/schemas/StudySpec"}
            examples:
              friction: {value: {name: "mu sweep", base: {grains: 2000, width: 50},
                                 vary: {friction: [0.2, 0.3, 0.5, 0.8], seed: [1, 2, 3]}}}
              points: {value: {name: "depth", vary: {seed: [1, 2]},
                               points: [{grains: 2000, width: 50}, {grains: 4000, width: 50}]}}
      responses:
        "202":
          description: Created; its runs are queued.
          headers:
            Location: {schema: {type: string, example: /studies/5b1c0e9f2a7d4c33}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Study"}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422":
          description: Field errors named where the value came from (base.grains,
            vary.friction[2], points[1].seed), or vary / points for the cap on runs.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "429":
          description: The queue already holds --queue-limit queued runs.
          headers:
            Retry-After: {schema: {type: integer}, description: Seconds.}
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
    get:
      summary: List studies, newest first (without their runs).
      parameters:
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 100, default: 20}}
        - name: page_token
          in: query
          description: The next_page_token of the previous page (opaque).
          schema: {type: string}
      responses:
        "200":
          description: One page.
          content:
            application/json:
              schema:
                type: object
                required: [studies, next_page_token]
                properties:
                  studies: {type: array, items: {$ref: "#/components/schemas/Study"}}
                  next_page_token: {type: [string, "null"]}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "422": {$ref: "#/components/responses/ValidationProblem"}
  /studies/{id}:
    parameters:
      - {$ref: "#/components/parameters/StudyId"}
    get:
      summary: One study, its state, counts, progress and runs.
      responses:
        "200":
          description: The study.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Study"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
    delete:
      summary: Remove a finished study with its runs and their files.
      security: [{bearer: []}, {}]
      responses:
        "204": {description: Removed.}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409":
          description: Some of its runs are queued or running (cancel it first).
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
  /studies/{id}/summary:
    parameters:
      - {$ref: "#/components/parameters/StudyId"}
    get:
      summary: The aggregates of the study's succeeded runs, per point of its non-seed axes.
      description: Stored with the study, recomputed when one of its runs finishes.
      responses:
        "200":
          description: The summary.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StudySummary"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
  /studies/{id}/runs.csv:
    parameters:
      - {$ref: "#/components/parameters/StudyId"}
    get:
      summary: "The per-run table (RFC 4180 CSV: id, status, the varied fields, the quantities)."
      responses:
        "200":
          description: The table; an unknown value is an empty cell.
          content:
            text/csv:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
  /studies/{id}/cancel:
    parameters:
      - {$ref: "#/components/parameters/StudyId"}
    post:
      summary: Cancel the study's queued and running runs.
      security: [{bearer: []}, {}]
      responses:
        "200":
          description: Cancelled.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Study"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
        "409":
          description: Every run of the study is finished already.
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
  /beds:
    post:
      summary: Upload a bed (a packing made elsewhere, or by `granular bed`) for runs to tilt.
      description: The bed's id is the hash of its grains (16 hex digits of the FNV-1a of the
        canonical document, the one GET /beds/{id}/data.json serves), so the same bed always
        gets the same id and a repeated upload answers 200 with it. The grains are checked
        (x in [0, width), no overlap deeper than 0.01 D, radii, at most 20000 free grains) and
        the bed measured (height, solid fraction, fabric). A run names it by its parameter
        `bed`; its grains and width are then the bed's.
      security: [{bearer: []}, {}]
      parameters:
        - {$ref: "#/components/parameters/IdempotencyKey"}
      requestBody:
        description: The bed document; at most 8 MiB (20000 grains take about 1.3 MB).
        content:
          application/json:
            schema: {$ref: "#/components/schemas/BedDocument"}
            examples:
              four_on_four:
                value:
                  width: 4.0
                  grain_position: [[0.5, 0], [1.5, 0], [2.5, 0], [3.5, 0], [1.0, 0.866025403784],
                                   [2.0, 0.866025403784], [3.0, 0.866025403784],
                                   [0.0, 0.866025403784]]
                  grain_radius: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
                  grain_fixed: [1, 1, 1, 1, 0, 0, 0, 0]
      responses:
        "201":
          description: Stored.
          headers:
            Location: {schema: {type: string, example: /beds/9c1e4f0a7b3d2e65}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Bed"}
        "200":
          description: That bed was uploaded before (the same id).
          headers:
            Location: {schema: {type: string, example: /beds/9c1e4f0a7b3d2e65}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Bed"}
        "400": {$ref: "#/components/responses/Problem"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "411": {$ref: "#/components/responses/Problem"}
        "413": {$ref: "#/components/responses/Problem"}
        "415": {$ref: "#/components/responses/Problem"}
        "422":
          description: A bad document (the key at fault named) or a bad packing (field
            `grains`, the grains named, e.g. "grains 4 and 6 overlap by 0.8 D").
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
        "503": {$ref: "#/components/responses/Problem"}
  /beds/{id}:
    parameters:
      - {$ref: "#/components/parameters/BedId"}
    get:
      summary: An uploaded bed.
      responses:
        "200":
          description: The bed.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Bed"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
  /beds/{id}/data.json:
    parameters:
      - {$ref: "#/components/parameters/BedId"}
    get:
      summary: The document of an uploaded bed, canonical (grain_fixed as 0 and 1).
      responses:
        "200":
          description: The bed document.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/BedDocument"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/Problem"}
  /:
    get:
      summary: The web page (from --web DIR); `/?run={id}` opens it on a run. Other static
        files of that folder are served under their names.
      parameters:
        - {name: run, in: query, schema: {type: string}}
      responses:
        "200":
          description: index.html
          content:
            text/html: {}
        "404": {$ref: "#/components/responses/Problem"}
components:
  securitySchemes:
    bearer: {type: http, scheme: bearer}
  parameters:
    Format:
      name: format
      in: query
      required: false
      description: json (the default) or csv (RFC 4180 with a header row, served as an attachment
        for spreadsheets and pandas.read_csv); any other value is a 422 naming format.
      schema: {type: string, enum: [json, csv], default: json}
    IdempotencyKey:
      name: Idempotency-Key
      in: header
      required: false
      description: 1 to 255 visible ASCII characters (bare or as a quoted string), unique to
        the client's intent. A retry with the same key and the same body (as the server reads
        it, whatever its spacing) creates nothing and answers 202 with what the first request
        made, its Location and `Idempotent-Replayed` true; the same key with another body is a
        422 naming Idempotency-Key; a malformed key a 400. Keys are kept in the database for
        24 hours, through restarts and crashes (the key is committed with the run).
      schema: {type: string, minLength: 1, maxLength: 255}
    RunId:
      name: id
      in: path
      required: true
      description: An opaque run id (16 lower-case hex digits).
      schema: {type: string}
    StudyId:
      name: id
      in: path
      required: true
      description: An opaque study id (16 lower-case hex digits).
      schema: {type: string}
    BedId:
      name: id
      in: path
      required: true
      description: A bed id (16 lower-case hex digits, the hash of the bed's grains).
      schema: {type: string}
  responses:
    Problem:
      description: A problem.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    ValidationProblem:
      description: Field errors, each naming its body field or query parameter.
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Unauthorized:
      description: Missing or wrong bearer token.
      headers:
        WWW-Authenticate: {schema: {type: string}}
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    NotSucceeded:
      description: The run has not succeeded (queued, running, failed or cancelled).
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
  schemas:
    Problem:
      type: object
      required: [type, title, status, detail, errors]
      properties:
        type: {type: string, description: "about:blank, or the validation problem type"}
        title: {type: string}
        status: {type: integer}
        detail: {type: string}
        errors:
          type: array
          items:
            type: object
            required: [field, message]
            properties:
              field: {type: string, description: "JSON name of the field (empty: the whole body)"}
              message: {type: string}
    RunParams:
      type: object
      additionalProperties: false
      description: Ranges, units and defaults in GET /params (schema) and
        api/include/nscd/api/run_params.hpp.
      properties:
        name: {type: string, maxLength: 200, default: ""}
        seed: {type: integer, minimum: 0, maximum: 9007199254740992, default: 1}
        grains: {type: integer, minimum: 10, maximum: 20000, default: 8000,
                 description: Not with height.}
        height: {type: number, minimum: 0, maximum: 200, default: 0, description: "The bed's
            depth in D, an alternative to grains at the given width: 0.818 height width /
            (pi <d^2> / 4) grains (the bed's measured height is in the result). 0: grains sets
            the bed; otherwise at least 2, and refused with grains (422 naming height). A run's
            params with a height leave grains out."}
        size_ratio: {type: number, minimum: 1, maximum: 3, default: 1.5}
        width: {type: number, minimum: 4, maximum: 400, default: 200, description: In D.}
        friction: {type: number, minimum: 0, maximum: 2, default: 0.5}
        preparation:
          type: string
          enum: [lattice_drop, rain, deposit]
          default: deposit
          description: "How the bed is prepared: lattice_drop (the grains dropped at once from a
            loose lattice just above the base), rain (grains entering one by one at random x,
            rain_height above the growing surface, at the flux rain_intensity) or deposit
            (sequential geometric deposition: each grain at its lowest stable place on the
            surface, then settled; LMGC90's depositInBox2D)."
        rain_intensity:
          type: number
          minimum: 0.01
          maximum: 100
          default: 1
          description: "Grains per D per sqrt(D/g); rain only: a value with another preparation
            is refused (422), null takes the default. The flux of entering grains per D of
            width; the rain, grains / (rain_intensity width), must last at most 5000 sqrt(D/g).
            A run's params carry it only when its preparation is rain."
        rain_height:
          type: number
          minimum: 1
          maximum: 100
          default: 10
          description: "In D; rain only, as rain_intensity. The height above the growing
            surface at which a grain enters, at rest. A run's params carry it only when its
            preparation is rain."
        preparation_friction: {type: number, minimum: 0, maximum: 2, default: 0.1,
                               description: "Friction of the preparation, of every protocol (the
                                 fall and the settling)."}
        preparation_tolerance: {type: number, minimum: 1.0e-8, maximum: 0.1, default: 0.001,
                                description: Gauss-Seidel tolerance of the preparation.}
        tilt_rate: {type: number, exclusiveMinimum: 0, maximum: 0.05, default: 0.001,
                    description: Degrees per step.}
        time_step: {type: number, exclusiveMinimum: 0, maximum: 0.1, default: 0.0031}
        tolerance: {type: number, minimum: 1.0e-8, maximum: 0.1, default: 0.0003,
                    description: Gauss-Seidel tolerance of the relaxation and the tilt.}
        snapshot_tolerance: {type: number, minimum: 1.0e-8, maximum: 0.1, default: 0.0001,
                             description: "Tolerance of the steps whose contacts are kept (the
                               snapshots the texture is measured on). Not below tolerance: off."}
        episode_tolerance: {type: number, minimum: 1.0e-8, maximum: 0.1, default: 0.001,
                            description: "Tolerance while the energy is above onset_energy; an
                              episode that dies is rerun at tolerance. Not above tolerance: off."}
        max_iterations: {type: integer, minimum: 1, maximum: 100000, default: 2000}
        check_every: {type: integer, minimum: 1, default: 5}
        theta_start: {type: number, minimum: 0, exclusiveMaximum: 60, default: 0}
        theta_max: {type: number, maximum: 80, default: 40}
        window: {type: number, exclusiveMinimum: 0, maximum: 20, default: 3}
        snapshot_every: {type: number, default: 0.1, description: "Degrees, in [tilt_rate, window]."}
        survey_every: {type: number, minimum: 0, maximum: 80, default: 0.5,
                       description: "Degrees between two snapshots of the survey, kept over the
                         whole tilt for GET /runs/{id}/clusters, rounded to a multiple of
                         snapshot_every (at least one); 0: none."}
        critical_xi: {type: number, minimum: 0, maximum: 1, default: 0,
                      description: "Critical contacts of the cluster analysis: eta >= 1 -
                        critical_xi (within 1e-9)."}
        series_every: {type: integer, minimum: 1, maximum: 10000, default: 1}
        settle_energy: {type: number, exclusiveMinimum: 0, maximum: 0.001, default: 1.0e-7,
                        description: m g D.}
        settle_time: {type: number, exclusiveMinimum: 0, maximum: 100, default: 1,
                      description: sqrt(D/g).}
        onset_energy: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.001,
                       description: m g D.}
        onset_flow_energy: {type: number, exclusiveMinimum: 0, maximum: 10, default: 0.01,
                            description: "m g D, greater than onset_energy."}
        onset_persistence_time: {type: number, minimum: 0, maximum: 100, default: 1,
                                 description: sqrt(D/g).}
        onset_run_past_time: {type: number, minimum: 0, maximum: 100, default: 0.5,
                              description: sqrt(D/g).}
        cycles: {type: integer, minimum: 0, maximum: 20, default: 0, description: "Avalanches
            followed to their arrest: after each onset the slope is held for hold_time, tilted
            back at tilt_rate until the bed is at rest (theta_stop), then tilted up again, for
            this many avalanches in all (GET /runs/{id}/avalanches). 0: the run ends
            onset_run_past_time after the onset."}
        hold_time: {type: number, minimum: 0, maximum: 1000, default: 0,
                    description: "sqrt(D/g); cycles: the slope held after each onset."}
        tilt_back_rate: {type: number, minimum: 0, maximum: 0.05, default: 0,
                         description: "Degrees per step; cycles: the tilt back after each
                           onset. 0: tilt_rate."}
        arrest_time_max: {type: number, exclusiveMinimum: 0, maximum: 3000, default: 300,
                          description: "sqrt(D/g); cycles: an avalanche not at rest this long
                            after its start ends the run (end arrest_time_max)."}
        sweep_order: {type: string, enum: [ordered, shuffled], default: ordered}
        convergence_norm: {type: string, description: "The Gauss-Seidel stopping test (the
            values in GET /params)."}
        solver: {type: string, enum: [nlgs, nncg], default: nlgs, description: "The tilt's
            solver: nonlinear Gauss-Seidel, or the same sweeps each followed by a nonsmooth
            nonlinear conjugate gradient step (with sweep_order ordered only). The bed is
            prepared by nlgs either way."}
        bed: {type: string, pattern: "^([0-9a-f]{16})?$", default: "",
              description: "Id of an uploaded bed (POST /beds) to tilt instead of a prepared
                one; its grains and width replace grains, size_ratio, width and seed's
                preparation."}
    Run:
      type: object
      required: [id, name, status, params, created_at, started_at, finished_at, progress,
                 result, error]
      properties:
        id: {type: string}
        name: {type: string}
        status: {type: string, enum: [queued, running, succeeded, failed, cancelled]}
        params: {$ref: "#/components/schemas/RunParams"}
        created_at: {type: string, format: date-time}
        started_at: {type: [string, "null"], format: date-time}
        finished_at: {type: [string, "null"], format: date-time}
        progress:
          type: object
          properties:
            phase: {type: [string, "null"], enum: [bed, relax, tilt, done, null]}
            fraction: {type: number, minimum: 0, maximum: 1}
            step: {type: integer, description: Steps of the current phase.}
            theta: {type: number}
        result:
          oneOf:
            - type: "null"
            - $ref: "#/components/schemas/RunResult"
        error: {type: [string, "null"]}
        study: {type: [string, "null"], description: The id of the study that holds the run
          (links.study is its resource); null for a run of its own.}
        attempts: {type: integer, description: Times a worker started the run (a restart after
            a crash or a shutdown counts).}
        checkpoint:
          type: object
          description: A run writes a checkpoint every --checkpoint-interval of wall time in its
            tilt and at a shutdown; after a crash or a restart it resumes from it, with the
            bits of an uninterrupted run (docs/reliability.md).
          properties:
            resumes: {type: integer, description: Times it resumed from a checkpoint.}
            resumed_from_step: {type: [integer, "null"], description: The tilt step the last
                resume went on from; null when it never resumed.}
            refused: {type: [string, "null"], description: "Why its last checkpoint was refused
                (another format version, a damaged file): it then started from its bed."}
        links:
          type: object
          additionalProperties: {type: string}
    RunResult:
      type: object
      properties:
        theta_c: {type: [number, "null"], description: Null when no avalanche by theta_max.}
        avalanched: {type: boolean}
        window: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        onset_step: {type: integer}
        contacts: {type: integer, description: Pooled over the window's snapshots.}
        snapshots: {type: integer}
        mean_eta: {type: [number, "null"]}
        bed_from_cache: {type: boolean}
        bed:
          type: object
          properties:
            free_grains: {type: integer}
            base_grains: {type: integer}
            height: {type: number}
            solid_fraction: {type: number}
            settled: {type: boolean}
            settle_steps: {type: integer, description: Every step of the preparation, the
                rain's included (0 for an uploaded bed).}
            fabric:
              description: The bed's own state before the tilt, at the run's friction; null
                when it could not be measured, absent from the runs made before it was.
              oneOf:
                - type: "null"
                - $ref: "#/components/schemas/BedFabric"
        end: {type: string, enum: [theta_max, onset, cycles, arrest_time_max], description: "Why
            the tilt ended: no avalanche by theta_max, onset_run_past_time after the onset (no
            cycles), the last cycle's avalanche at rest, or an avalanche still moving at
            arrest_time_max."}
        avalanches:
          type: array
          description: The avalanches of GET /runs/{id}/avalanches without their velocity
            profiles; empty without cycles, absent from the runs made before them.
          items: {type: object}
        precursors:
          type: array
          description: Episodes of motion (kinetic energy per grain above onset_energy) that
            died before the avalanche, in increasing theta (core/include/nscd/experiment/onset.hpp).
          items:
            type: object
            required: [theta_start, theta_end, theta_peak, peak_energy]
            properties:
              theta_start: {type: number}
              theta_end: {type: number}
              theta_peak: {type: number}
              peak_energy: {type: number, description: In m g D per grain.}
        precursor_bursts:
          type: array
          description: "The bursts of kinetic energy that ended before theta_c, as
            GET /runs/{id}/clusters lists them (docs/clusters.md); not the onset's episodes
            of `precursors`."
          items: {type: object}
        survey_snapshots: {type: integer, description: The survey's snapshots outside the window.}
        susceptibility_peak: {type: [number, "null"], description: "The largest susceptibility
            of the critical contacts' clusters (GET /runs/{id}/clusters)."}
        cluster_exponent: {type: [number, "null"], description: The fitted exponent of the
            susceptibility's power law.}
        relax_steps: {type: integer}
        tilt_steps: {type: integer}
        unconverged_steps: {type: integer, description: Tilt steps that reached max_iterations
            without passing the convergence test.}
        fallback_steps: {type: integer, description: "Tilt steps on which solver nncg reached
            max_iterations and Gauss-Seidel solved the step again from the same start (their
            sweeps count both); 0 with nlgs."}
        episodes_rerun: {type: integer, description: Episodes of motion that died at
            episode_tolerance and were run again at tolerance.}
        max_penetration: {type: number, description: Deepest overlap of two grains over the
            tilt, in D.}
        tilt_rate_per_time: {type: number, description: tilt_rate / time_step, degrees per
            sqrt(D/g).}
        wall_seconds: {type: number}
        bed_seconds: {type: number}
        relax_seconds: {type: number}
        tilt_seconds: {type: number}
        avalanche_seconds: {type: number, description: The part of tilt_seconds from theta_c
            on; 0 without avalanche.}
        analysis_seconds: {type: number}
        write_seconds: {type: number}
        resumed_from_step: {type: [integer, "null"], description: The tilt step of the
            checkpoint the last attempt resumed from; null when it started from its bed.}
        checkpoints:
          type: object
          description: What the last attempt's checkpoints cost.
          properties:
            written: {type: integer}
            failed: {type: integer, description: Writes that failed (a full disk); the run
                went on.}
            max_capture_seconds: {type: number, description: Longest wait of the tilt for a
                copy of its state (the write runs on another thread).}
            max_write_seconds: {type: number}
            last_bytes: {type: integer, description: Size of the last checkpoint, its snapshots' files
              included.}
        program_version: {type: string}
    Texture:
      type: object
      description: SPEC section 4; every per-xi array has the length of xi; undefined values
        are null.
      required: [theta_c, window, snapshots, contacts, mean_eta, xi, p_xi, mean_force, fabric,
                 fabric_all, stress_direction, gravity_direction, eta_polar, force_pdf,
                 weak_fraction_c005, very_weak_fraction_c005, strong_fraction]
      properties:
        theta_c: {type: [number, "null"]}
        window: {type: array, items: {type: number}}
        snapshots: {type: integer}
        contacts: {type: integer}
        mean_eta: {type: [number, "null"]}
        xi: {type: array, items: {type: number}}
        p_xi: {type: array, items: {type: number}}
        mean_force: {type: array, items: {type: [number, "null"]}}
        fabric: {$ref: "#/components/schemas/PrincipalArrays"}
        fabric_all: {$ref: "#/components/schemas/Principal"}
        stress_direction: {type: [number, "null"]}
        gravity_direction: {type: number}
        eta_polar:
          type: object
          properties:
            phi: {type: array, items: {type: number}}
            eta: {type: array, items: {type: [number, "null"]}}
            count: {type: array, items: {type: integer}}
        force_pdf:
          type: object
          properties:
            xi: {type: number}
            edges: {type: array, items: {type: number}}
            density: {type: array, items: {type: number}}
        weak_fraction_c005: {type: [number, "null"]}
        very_weak_fraction_c005: {type: [number, "null"]}
        strong_fraction: {type: [number, "null"]}
    BedFabric:
      type: object
      description: "The contacts and forces found by one solver step of the bed from rest under
        gravity at theta = 0. Directions in degrees in (-90, 90], anticlockwise from +x (x along
        the bed, y up: 90 is vertical)."
      required: [friction, contacts, coordination, rattler_fraction, fabric_all, fabric_strong,
                 layer_thickness, solid_fraction_profile, sweeps, converged]
      properties:
        friction: {type: number, description: The friction of the step (a run's `friction`; 0.5
            for an uploaded bed).}
        contacts: {type: integer, description: Active contacts.}
        coordination: {type: number, description: Mean active contacts per free grain.}
        rattler_fraction: {type: number, minimum: 0, maximum: 1, description: Share of the free
            grains with fewer than 2 contacts.}
        fabric_all: {$ref: "#/components/schemas/ContactFabric"}
        fabric_strong:
          description: The contacts with F/F_h > 1 (a force above the mean of their depth
            layer).
          allOf:
            - $ref: "#/components/schemas/ContactFabric"
        layer_thickness: {type: number, description: In D.}
        solid_fraction_profile:
          type: array
          description: "The solid fraction of each layer, from the base (y = 0) up to the bed's
            height: layer k spans [k, k + 1] layer_thickness."
          items: {type: number}
        sweeps: {type: integer, description: Gauss-Seidel sweeps of the step.}
        converged: {type: boolean}
    ContactFabric:
      type: object
      description: The fabric tensor of a set of contacts; its values are null without contacts.
      properties:
        contacts: {type: integer}
        lambda1: {type: [number, "null"]}
        lambda2: {type: [number, "null"]}
        anisotropy: {type: [number, "null"], description: 2 (lambda1 - lambda2).}
        direction: {type: [number, "null"], description: The major principal direction, in
            degrees.}
    Principal:
      type: object
      properties:
        lambda1: {type: [number, "null"]}
        lambda2: {type: [number, "null"]}
        anisotropy: {type: [number, "null"]}
        direction: {type: [number, "null"]}
    PrincipalArrays:
      type: object
      properties:
        lambda1: {type: array, items: {type: [number, "null"]}}
        lambda2: {type: array, items: {type: [number, "null"]}}
        anisotropy: {type: array, items: {type: [number, "null"]}}
        direction: {type: array, items: {type: [number, "null"]}}
    Avalanches:
      type: object
      required: [end, avalanches]
      properties:
        end: {type: [string, "null"], description: "The result's end; null for a run file
            written before there were cycles."}
        avalanches:
          type: array
          items:
            type: object
            required: [index, theta_start, theta_stop, hysteresis, duration, arrested]
            properties:
              index: {type: integer}
              theta_start: {type: number, description: "Degrees: where the kinetic energy per
                  grain rose above onset_energy (theta_c for the first)."}
              theta_stop: {type: number, description: "Degrees: where it fell below it to stay
                  below for onset_persistence_time."}
              hysteresis: {type: number, description: theta_start - theta_stop.}
              start_step: {type: integer}
              stop_step: {type: integer}
              duration: {type: number, description: sqrt(D/g).}
              peak_energy: {type: number, description: m g D per grain.}
              theta_peak: {type: number}
              peak_time: {type: number, description: sqrt(D/g) after the start.}
              energy_released: {type: number, description: "Work of gravity on the grains
                  from the start to the rest, m g D per grain."}
              mobilised: {type: integer, description: Grains displaced by more than 1 D.}
              flowing_depth: {type: number, description: "D: from the surface down to the
                  lowest 1 D slab moving at 10 % of the fastest, at the peak."}
              height_before: {type: number}
              height_after: {type: number}
              rest_theta: {type: number, description: "Degrees: the slope where the rest was
                  proven, where the next rise starts."}
              arrested: {type: boolean, description: False when arrest_time_max ended it.}
              aftershocks: {type: integer, description: "Bursts above onset_energy after the
                  stop, before the bed was at rest."}
              peak_profile: {$ref: "#/components/schemas/VelocityProfile"}
              profiles:
                type: array
                description: At 1, 2, 4, ... sqrt(D/g) after the start, while it moves.
                items: {$ref: "#/components/schemas/VelocityProfile"}
    VelocityProfile:
      type: object
      properties:
        time: {type: number, description: sqrt(D/g) after the avalanche's start.}
        theta: {type: number}
        energy: {type: number}
        y: {type: array, items: {type: number}, description: Slab centres above the base, D.}
        vx: {type: array, items: {type: number}, description: "Mean v_x of the grains of
            each 1 D slab, sqrt(g D)."}
    Series:
      type: object
      properties:
        every: {type: integer}
        step: {type: array, items: {type: integer}}
        theta: {type: array, items: {type: number}}
        mean_eta: {type: array, items: {type: number}}
        kinetic_energy: {type: array, items: {type: number}}
        contacts: {type: array, items: {type: integer}}
        iterations: {type: array, items: {type: integer}}
        residual: {type: array, items: {type: [number, "null"]}}
        converged: {type: array, items: {type: boolean}}
        penetration: {type: array, items: {type: [number, "null"]}, description: Deepest
            overlap of two grains at the step's detection, in D.}
    Network:
      type: object
      properties:
        theta: {type: number}
        step: {type: integer}
        width: {type: number}
        snapshot_thetas: {type: array, items: {type: number},
                          description: The slopes of every snapshot, the window's and the
                            survey's, in increasing theta.}
        survey: {type: boolean, description: The snapshot is one of the survey's, outside
            the window.}
        critical_xi: {type: number, description: The xi of contacts.cluster.}
        grains:
          type: object
          properties:
            x: {type: array, items: {type: number}}
            y: {type: array, items: {type: number}}
            r: {type: array, items: {type: number}}
            fixed: {type: array, items: {type: boolean}}
        contacts:
          type: object
          properties:
            a: {type: array, items: {type: integer}}
            b: {type: array, items: {type: integer}}
            force: {type: array, items: {type: number}, description: F / F_h.}
            eta: {type: array, items: {type: number}}
            cluster: {type: array, items: {type: integer}, description: The contact's
                cluster of critical contacts, 0 the largest; -1 when it is not critical.}
    Clusters:
      type: object
      description: Per snapshot (the survey's and the window's, increasing theta) the
        critical contacts and their clusters; null where undefined.
      properties:
        theta_c: {type: [number, "null"]}
        xi: {type: number}
        threshold_tolerance: {type: number}
        includes_base_contacts: {type: boolean}
        shuffles: {type: integer}
        window: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        snapshots:
          type: object
          description: Arrays indexed alike.
          properties:
            theta: {type: array, items: {type: number}}
            step: {type: array, items: {type: integer}}
            in_window: {type: array, items: {type: boolean}}
            contacts: {type: array, items: {type: integer}}
            critical: {type: array, items: {type: integer}}
            critical_fraction: {type: array, items: {type: number}}
            clusters: {type: array, items: {type: integer}}
            largest_contacts: {type: array, items: {type: integer}}
            largest_grains: {type: array, items: {type: integer}}
            largest_extent_x: {type: array, items: {type: number}, description: D, unwrapped
                across the periodic seam.}
            largest_extent_y: {type: array, items: {type: number}}
            susceptibility: {type: array, items: {type: number}, description: sum s^2 / sum s
                over the clusters (s their contacts).}
            random_susceptibility: {type: array, items: {type: number}, description: The
                susceptibility of as many critical contacts placed at random among the
                snapshot's contacts (mean over `shuffles` placements), the reference without
                correlations.}
            correlation_length: {type: array, items: {type: number}, description: The radii
                of gyration of the clusters weighted by s / sum s, in D.}
        distributions:
          type: array
          items:
            type: object
            properties:
              theta: {type: number}
              step: {type: integer}
              edges: {type: array, items: {type: integer}, description: "Bins [2^k, 2^(k+1))
                  of the clusters' contacts."}
              count: {type: array, items: {type: integer}}
              density: {type: array, items: {type: number}}
        fit:
          description: chi = prefactor (theta_c - theta)^-exponent over [low, high] degrees
            of theta_c - theta; null without theta_c or with fewer than three points.
          oneOf:
            - type: "null"
            - type: object
              properties:
                exponent: {type: number}
                exponent_error: {type: number}
                prefactor: {type: number}
                low: {type: number}
                high: {type: number}
                points: {type: integer}
        fit_range: {type: array, items: {type: number}}
        susceptibility_peak: {type: [number, "null"]}
        susceptibility_peak_theta: {type: [number, "null"]}
        precursors:
          type: array
          description: Bursts of kinetic energy that ended before theta_c.
          items:
            type: object
            properties:
              theta_start: {type: number}
              theta_peak: {type: number}
              theta_end: {type: number}
              baseline: {type: number, description: m g D per free grain.}
              peak_energy: {type: number}
              energy_released: {type: number}
              grains_moved: {type: [integer, "null"]}
              snapshot_before: {type: [number, "null"]}
              snapshot_after: {type: [number, "null"]}
        precursor_settings:
          type: object
          properties:
            baseline_window: {type: number}
            factor: {type: number}
            floor_energy: {type: number}
            moved_distance: {type: number}
    StudySpec:
      type: object
      additionalProperties: false
      properties:
        name: {type: string, maxLength: 200, default: ""}
        base:
          description: Run parameters (RunParams without name) shared by every run.
          type: object
        vary:
          description: Axes, each a run parameter with its non-empty array of distinct values
            (at most 200); their product is taken.
          type: object
          additionalProperties: {type: array, minItems: 1, maxItems: 200}
        points:
          description: Explicit sets of run parameters, each combined with every combination
            of vary; a field is in vary or in the points, not both.
          type: array
          maxItems: 200
          items: {type: object}
    Study:
      type: object
      required: [id, name, status, spec, axes, created_at, runs_total, counts, progress, links]
      properties:
        id: {type: string}
        name: {type: string}
        status:
          type: string
          enum: [queued, running, succeeded, failed, cancelled]
          description: queued while no run has started, running while any is queued or
            running; then cancelled (if asked), failed (if any run failed) or succeeded.
        spec: {$ref: "#/components/schemas/StudySpec"}
        axes: {type: array, items: {type: string}, description: The varied fields in expansion
            order, seed last.}
        created_at: {type: string, format: date-time}
        runs_total: {type: integer}
        counts:
          type: object
          properties:
            queued: {type: integer}
            running: {type: integer}
            succeeded: {type: integer}
            failed: {type: integer}
            cancelled: {type: integer}
        progress: {type: number, minimum: 0, maximum: 1}
        runs:
          description: Absent from GET /studies.
          type: array
          items:
            type: object
            required: [id, status, point, progress, theta_c, links]
            properties:
              id: {type: string}
              status: {type: string, enum: [queued, running, succeeded, failed, cancelled]}
              point: {type: object, description: The run's values of the varied fields.}
              progress: {type: number, minimum: 0, maximum: 1}
              theta_c: {type: [number, "null"]}
              links: {type: object, additionalProperties: {type: string}}
        links:
          type: object
          additionalProperties: {type: string}
    Statistics:
      type: object
      required: [n, mean, sd, ci95]
      description: Over the point's succeeded runs that define the quantity; sd with n - 1,
        ci95 the 95 % interval of the mean (Student's t); directions averaged as axes
        (within 90 degrees of the first), the mean wrapped into (-90, 90].
      properties:
        n: {type: integer}
        mean: {type: [number, "null"]}
        sd: {type: [number, "null"]}
        ci95:
          oneOf:
            - type: "null"
            - {type: array, items: {type: number}, minItems: 2, maxItems: 2}
    StudySummary:
      type: object
      required: [study, axes, xi, quantities, points, runs, updated_at]
      properties:
        study: {type: string}
        axes: {type: array, items: {type: string}, description: The varied fields but seed.}
        xi: {type: [array, "null"], items: {type: number}}
        quantities:
          type: array
          items:
            type: string
            enum: [theta_c, p_xi_0, p_xi_005, a_0, a_all, fabric_direction, stress_direction,
                   weak_fraction_c005, low_mobilisation, cluster_exponent, susceptibility_peak,
                   theta_stop, hysteresis]
          description: "theta_c; p_xi at xi = 0 and 0.05; a_xi at 0; the whole packing's
            anisotropy and direction; the major stress direction; the share of C_0.05 in the
            weak network; the share of contacts with eta < 0.3; the fitted exponent and the
            peak of the critical contacts' susceptibility (GET /runs/{id}/clusters); the
            first avalanche's theta_stop and theta_c - theta_stop (runs with cycles, GET
            /runs/{id}/avalanches)."
        depth_law:
          type: object
          description: "A study that varies height: h(theta) = A (tan theta_2 - tan theta) /
            (tan theta - tan theta_1) fitted to the points' mean theta_stop (stop, h_stop) and
            mean theta_c (start, h_start) against their height; null where the points give
            no fit."
          properties:
            stop: {type: [object, "null"]}
            start: {type: [object, "null"]}
        points:
          type: array
          items:
            type: object
            required: [point, runs, succeeded, run_ids, stats, p_xi_mean, a_xi_mean]
            properties:
              point: {type: object}
              runs: {type: integer}
              succeeded: {type: integer}
              run_ids: {type: array, items: {type: string}}
              stats:
                type: object
                additionalProperties: {$ref: "#/components/schemas/Statistics"}
              p_xi_mean: {type: array, items: {type: [number, "null"]}}
              a_xi_mean: {type: array, items: {type: [number, "null"]}}
        runs:
          type: array
          items:
            type: object
            required: [id, status, point]
            properties:
              id: {type: string}
              status: {type: string}
              point: {type: object}
        updated_at: {type: string, format: date-time}
    BedDocument:
      type: object
      additionalProperties: false
      required: [width, grain_position, grain_radius, grain_fixed]
      description: A packing, with the names of a snapshot's datasets (SPEC section 5); the
        arrays have one entry per grain, in the same order. Lengths in D. The velocities are
        optional (absent, the bed starts at rest); `granular bed` exports a rain's, so that a
        run on the bed tilts to the bits of the run that rained it. A bed at rest has the same
        document and id with or without them.
      properties:
        width: {type: number, minimum: 4, maximum: 400, description: The periodic width.}
        grain_position:
          type: array
          maxItems: 40000
          description: "[x, y] of each grain, x in [0, width), |y| <= 1e6."
          items: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        grain_radius: {type: array, maxItems: 40000, items: {type: number}}
        grain_fixed:
          type: array
          maxItems: 40000
          description: 1 (or true) for a grain of the rough base, which never moves.
          items:
            oneOf:
              - {type: integer, enum: [0, 1]}
              - {type: boolean}
        grain_velocity:
          type: array
          maxItems: 40000
          description: "[vx, vy] of each grain, in sqrt(g D), each at most 1000 in size."
          items: {type: array, items: {type: number}, minItems: 2, maxItems: 2}
        grain_angular_velocity:
          type: array
          maxItems: 40000
          description: Of each grain, in sqrt(g / D), at most 1000 in size.
          items: {type: number}
    Bed:
      type: object
      required: [id, width, free_grains, base_grains, height, solid_fraction]
      properties:
        id: {type: string, pattern: "^[0-9a-f]{16}$"}
        width: {type: number}
        free_grains: {type: integer}
        base_grains: {type: integer}
        height: {type: number, description: Mean height of the free surface above y = 0, in D.}
        solid_fraction: {type: number, description: "In the band [2 D, height - 2 D] (0 when the
            bed is thinner)."}
        fabric:
          description: The bed's fabric at rest, measured at friction 0.5 when it was uploaded;
            absent from the beds uploaded before it was.
          oneOf:
            - type: "null"
            - $ref: "#/components/schemas/BedFabric"
    Health:
      type: object
      properties:
        status: {type: string, enum: [ok, error]}
        version: {type: string}
        schema_version: {type: integer}
        workers: {type: integer}
        busy_workers: {type: integer}
        queue_limit: {type: integer}
        runs:
          type: object
          properties:
            queued: {type: integer}
            running: {type: integer}
            succeeded: {type: integer}
            failed: {type: integer}
            cancelled: {type: integer}
