# Render a manifest with a Kubernetes Indexed Job: every pod runs one shard.
#
#   kubectl apply -f deploy/kubernetes/illume-batch.yaml
#
# Kubernetes gives pod i of an Indexed Job JOB_COMPLETION_INDEX=i; illume
# reads it and takes the shard count from --shards, which must equal
# `completions` (a test checks that they agree). Pod i renders the jobs k
# with k mod N = i of the manifest.
#
# The manifest and the outputs live on a volume every pod mounts (here a
# ReadWriteMany claim named illume-renders, which you create). Outputs are
# written atomically and existing ones are skipped, so a failed pod that
# Kubernetes retries (backoffLimitPerIndex), or the Job deleted and applied
# again, still ends with the images of one run. Each pod appends a line per
# job to /renders/out/report.jsonl.
apiVersion: batch/v1
kind: Job
metadata:
  name: illume-batch
spec:
  completionMode: Indexed
  # The number of shards: keep the three equal (completions, parallelism, --shards).
  completions: 4
  parallelism: 4
  # Retry each shard on its own, up to twice.
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: illume
          # An image with the illume binary on PATH (build it from this repository).
          image: illume:latest
          command: ["illume", "batch"]
          args: ["/renders/jobs.jsonl", "--out", "/renders/out", "--shards", "4"]
          env:
            # Match the renderer's threads to the CPU request.
            - name: RAYON_NUM_THREADS
              value: "2"
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
          volumeMounts:
            - name: renders
              mountPath: /renders
      volumes:
        - name: renders
          persistentVolumeClaim:
            claimName: illume-renders
